# shadeplay: the service on Debian slim with Mesa's EGL (llvmpipe; a GPU driver where
# the host provides one).  Build from the repository root:
#   docker build -f docker/Dockerfile -t shadeplay .
# Not built in CI: no Docker engine runs on the project's machines.
FROM debian:bookworm-slim

# The same system packages as `make run` / `make test`, from the same script.
COPY scripts/install-system-deps.sh /tmp/install-system-deps.sh
RUN sh /tmp/install-system-deps.sh && rm -rf /var/lib/apt/lists/* /tmp/install-system-deps.sh

RUN useradd --create-home --uid 10001 shadeplay
WORKDIR /app
COPY pyproject.toml README.md ./
COPY server ./server
COPY shaders ./shaders
COPY static ./static
COPY docs/examples ./docs/examples
RUN python3 -m venv /opt/venv && /opt/venv/bin/pip install --no-cache-dir .

ENV SHADEPLAY_HOST=0.0.0.0 \
    SHADEPLAY_SHADER_DIR=/app/shaders \
    MESA_SHADER_CACHE_DIR=/tmp/mesa-shader-cache
USER shadeplay
EXPOSE 8000
CMD ["/opt/venv/bin/python", "-m", "server"]
