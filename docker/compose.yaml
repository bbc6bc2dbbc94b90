# shadeplay scaled out on one host (or, with the same images, on many): N service
# replicas behind nginx, Redis as the shared job queue, and queue workers that render and
# grade batch and async jobs.  Interactive renders stay on each replica's own render
# processes.  See docs/deploy.md; tests/robustness/test_topology.py runs this topology on
# loopback (Debian's nginx and redis-server, the same nginx.conf, redis.conf and
# redis-start.sh) and kills a replica and a worker under load.
#
#   openssl rand -hex 32 > docker/redis_password.txt   # once; never committed
#   docker compose -f docker/compose.yaml up --build --scale web=3 --scale worker=2

name: shadeplay

x-shadeplay: &shadeplay
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: shadeplay:latest
  read_only: true
  tmpfs: ["/tmp"]
  environment:
    # The ACL user in the URL, its password from the secret (not in the environment).
    SHADEPLAY_REDIS_URL: redis://shadeplay@redis:6379/0
    SHADEPLAY_REDIS_PASSWORD_FILE: /run/secrets/redis_password
    SHADEPLAY_WORKERS: "2"
    LP_NUM_THREADS: "2"
    # A bearer token on every /v1 route (docs/security.md), from a file on the shared data
    # volume that every replica re-reads when it changes (docs/deploy.md: adding a token).
    SHADEPLAY_AUTH: required
    SHADEPLAY_TOKENS_FILE: /data/tokens.json
  secrets: [redis_password]
  volumes:
    - assets:/data
    - mesa-cache:/cache
  depends_on:
    redis:
      condition: service_healthy
  restart: unless-stopped

services:
  web:
    <<: *shadeplay
    command: ["/opt/venv/bin/python", "-m", "server"]

  worker:
    <<: *shadeplay
    command: ["/opt/venv/bin/python", "-m", "server", "worker"]
    healthcheck:
      disable: true

  redis:
    # Redis 7 on Debian 12.  Third-party images are pinned by version here; pin them by
    # digest where you deploy (docs/deploy.md: this project's machines reach no registry).
    image: redis:7.4.2-bookworm
    user: redis
    # An ACL user "shadeplay" with the secret's password, the default user off; maxmemory
    # with noeviction (docker/redis.conf).  Never published: only the compose network.
    command: ["sh", "/etc/shadeplay/redis-start.sh", "/run/secrets/redis_password"]
    environment:
      REDIS_ACL_DIR: /tmp
    secrets: [redis_password]
    read_only: true
    tmpfs: ["/tmp"]
    volumes:
      - ./redis-start.sh:/etc/shadeplay/redis-start.sh:ro
      - ./redis.conf:/etc/shadeplay/redis.conf:ro
      - redis:/data
    healthcheck:
      test: ["CMD-SHELL", "redis-cli --user shadeplay --pass \"$$(cat /run/secrets/redis_password)\" --no-auth-warning ping | grep -q PONG"]
      interval: 5s
      retries: 12
    restart: unless-stopped

  proxy:
    # nginx 1.27.3 or later: the upstream's "resolve" finds every web replica through
    # Docker's DNS (docker/nginx.conf).
    image: nginx:1.28.0-bookworm
    read_only: true
    tmpfs: ["/var/cache/nginx", "/var/run", "/tmp"]
    volumes: ["./nginx.conf:/etc/nginx/conf.d/default.conf:ro"]
    ports: ["8000:80"]
    depends_on: [web]
    restart: unless-stopped

secrets:
  redis_password:
    file: ./redis_password.txt

volumes:
  assets: {}      # uploaded assets, shared by every replica and worker
  mesa-cache: {}
  redis: {}
