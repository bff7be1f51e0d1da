# syntax=docker/dockerfile:1
# Grasp-planning service image: `docker build -f deploy/docker/service.Dockerfile -t fuzzygrasp/service .`
# (build context = the repository root).
#
# Decisions:
# - python:3.11.11-slim-bookworm, pinned by version (the project is tested on CPython 3.11, Debian 12).
# - Two stages: the builder makes /opt/venv from requirements.lock used as a *constraints* file with
#   the `service` extra, so only what the service imports is installed, every version exactly the
#   lock's; the runtime stage copies that venv and nothing else (no pip cache, no compiler).
# - The wheel is the whole fuzzygrasp.* namespace: pyproject's package list names client/, service/,
#   simulator/ and deploy/, so all four are copied. Of deploy/ only its modules: it also holds the
#   git-ignored dev certificates (deploy/zenoh/certs), which must never enter a layer.
# - ENTRYPOINT is the `grasp-service` console script from that wheel.
# - No Debian packages: every native library the `service` extra's wheels link against ships in
#   the wheels or the base image (libc, libstdc++, zlib). Open3D, which wanted libGL/EGL/X11, is
#   the `cloud` extra and is not installed here.
# - Runs as uid 10001 (non-root, no shell login); HTTP binds 0.0.0.0:8000 inside the container,
#   zenoh listens on nothing and connects to the router (GRASP_ZENOH_CONFIG).
# - HEALTHCHECK with python's urllib (no curl in the image); /healthz stays open when the token is on.

FROM python:3.11.11-slim-bookworm AS builder
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH
WORKDIR /src
COPY requirements.lock pyproject.toml README.md ./
COPY client ./client
COPY service ./service
COPY simulator ./simulator
COPY deploy/*.py ./deploy/
RUN pip install --constraint requirements.lock ".[service]"

FROM python:3.11.11-slim-bookworm
RUN useradd --uid 10001 --no-create-home --shell /usr/sbin/nologin grasp
COPY --from=builder /opt/venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    GRASP_HTTP_HOST=0.0.0.0 \
    GRASP_HTTP_PORT=8000 \
    GRASP_ZENOH_MODE=client \
    GRASP_ZENOH_LISTEN= \
    GRASP_ZENOH_CONFIG=/etc/zenoh/service-client.json5 \
    GRASP_WORKERS=2 \
    GRASP_LOG_FORMAT=json
COPY deploy/zenoh/service-client.json5 /etc/zenoh/service-client.json5
USER 10001:10001
WORKDIR /home/grasp
EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=3s --start-period=30s --retries=3 \
  CMD ["python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status == 200 else 1)"]
STOPSIGNAL SIGTERM
ENTRYPOINT ["grasp-service"]
