# shadeplay scaled out on one host (or, with the same images, on many): N service
# replicas behind nginx, Redis as the shared job queue, and queue workers that render and
# grade batch and async jobs.  Interactive renders stay on each replica's own render
# processes.  See docs/deploy.md.
#
#   docker compose -f docker/compose.yaml up --build --scale web=3 --scale worker=2

name: shadeplay

x-shadeplay: &shadeplay
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: shadeplay:latest
  read_only: true
  tmpfs: ["/tmp"]
  environment: &env
    SHADEPLAY_REDIS_URL: redis://redis:6379/0
    SHADEPLAY_WORKERS: "2"
    LP_NUM_THREADS: "2"
  volumes:
    - assets:/data
    - mesa-cache:/cache
  depends_on: [redis]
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
    image: redis:7-bookworm
    command: ["redis-server", "--appendonly", "yes"]
    volumes: ["redis:/data"]
    restart: unless-stopped

  proxy:
    image: nginx:1.27-bookworm
    volumes: ["./nginx.conf:/etc/nginx/conf.d/default.conf:ro"]
    ports: ["8000:80"]
    depends_on: [web]
    restart: unless-stopped

volumes:
  assets: {}      # uploaded assets, shared by every replica and worker
  mesa-cache: {}
  redis: {}
