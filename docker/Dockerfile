# shadeplay: the service on Debian slim with Mesa's EGL (llvmpipe; the NVIDIA driver where
# the host provides one, see docs/deploy.md).  Build from the repository root:
#   docker build -f docker/Dockerfile -t shadeplay .
# Not built in CI: no Docker engine runs on the project's machines (docs/deploy.md).
FROM debian:bookworm-slim

# The same system packages as `make run` / `make test`, from the same script: the GL
# runtime (libegl1, libegl-mesa0, libgl1, libgl1-mesa-dri; libglvnd comes with libegl1
# and libgl1) and python3 with venv.  Nothing else.
COPY scripts/install-system-deps.sh /tmp/install-system-deps.sh
RUN sh /tmp/install-system-deps.sh \
    && rm -rf /var/lib/apt/lists/* /tmp/install-system-deps.sh

WORKDIR /app
COPY pyproject.toml README.md ./
COPY server ./server
RUN python3 -m venv /opt/venv \
    && /opt/venv/bin/pip install --no-cache-dir .
COPY shaders ./shaders
COPY static ./static
COPY docs/examples ./docs/examples

# Writable state lives on volumes (or tmpfs), so the root filesystem can be read-only:
# uploaded assets and jobs in /data, Mesa's shader cache in /cache.
RUN useradd --system --uid 10001 --home-dir /app --shell /usr/sbin/nologin shadeplay \
    && mkdir -p /data /cache \
    && chown 10001:10001 /data /cache
VOLUME ["/data", "/cache"]

ENV SHADEPLAY_HOST=0.0.0.0 \
    SHADEPLAY_PORT=8000 \
    SHADEPLAY_WORKERS=2 \
    SHADEPLAY_SHADER_DIR=/app/shaders \
    SHADEPLAY_ASSET_DIR=/data/assets \
    SHADEPLAY_JOBS_DB=/data/jobs.sqlite3 \
    MESA_SHADER_CACHE_DIR=/cache/mesa \
    LP_NUM_THREADS=2 \
    PYTHONDONTWRITEBYTECODE=1

USER 10001:10001
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
    CMD ["/opt/venv/bin/python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status == 200 else 1)"]
CMD ["/opt/venv/bin/python", "-m", "server"]
