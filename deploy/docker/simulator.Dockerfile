# syntax=docker/dockerfile:1
# MuJoCo Baxter simulator image: `docker build -f deploy/docker/simulator.Dockerfile -t fuzzygrasp/simulator .`
# (build context = the repository root). It is a robot: a Zenoh client of the router, nothing listens.
#
# Decisions:
# - Same pinned base, lock-as-constraints scheme and package folders as the service image (the wheel
#   is the whole fuzzygrasp.* namespace), with the `sim` extra; ENTRYPOINT is the `grasp-sim`
#   console script.
# - Headless rendering with OSMesa (MUJOCO_GL=osmesa): no GPU or display in a container by default;
#   switch to MUJOCO_GL=egl with libegl-mesa0 / a GPU runtime where one exists.
# - Runs as uid 10001; writes reports under /home/grasp/out (mount a volume there).
# - No health check: it is a batch job (`grasp-sim trials ...`) that exits when its trials are done.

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
RUN pip install --constraint requirements.lock ".[sim]"

FROM python:3.11.11-slim-bookworm
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libosmesa6=22.3.6-1+deb12u2 \
      libgl1=1.6.0-1 \
      libgomp1=12.2.0-14+deb12u1 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --uid 10001 --create-home --shell /usr/sbin/nologin grasp
COPY --from=builder /opt/venv /opt/venv
COPY deploy/zenoh/robot-client.json5 /etc/zenoh/robot-client.json5
ENV PATH=/opt/venv/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    MUJOCO_GL=osmesa \
    PYOPENGL_PLATFORM=osmesa
USER 10001:10001
WORKDIR /home/grasp
RUN mkdir -p /home/grasp/out
ENTRYPOINT ["grasp-sim"]
CMD ["trials", "--transport", "zenoh", "--service", "zenoh://tls/zenoh-router:7447?mode=client&config=/etc/zenoh/robot-client.json5", "--trials", "10", "--json", "/home/grasp/out/trials.json"]
