# syntax=docker/dockerfile:1
# Zenoh router image: `docker build -f deploy/docker/router.Dockerfile -t fuzzygrasp/zenoh-router .`
#
# Decisions:
# - It runs deploy/router.py (a zenoh session in router mode from the eclipse-zenoh wheel), the
#   same code the topology tests exercise, rather than the zenohd binary, which PyPI does not
#   ship. eclipse/zenoh:<same version> (zenohd -c /etc/zenoh/router.json5) is a drop-in
#   replacement: the json5 config is the same.
# - eclipse-zenoh pinned to the lock's version; nothing else installed; uid 10001.
# - The health check opens a TCP connection to the listener (the router has no HTTP).

FROM python:3.11.11-slim-bookworm
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONUNBUFFERED=1
WORKDIR /opt/grasp
COPY requirements.lock ./
RUN grep -E '^eclipse-zenoh==' requirements.lock > zenoh.txt \
 && pip install --requirement zenoh.txt \
 && useradd --uid 10001 --no-create-home --shell /usr/sbin/nologin zenoh
COPY deploy/__init__.py deploy/router.py ./deploy/
COPY deploy/zenoh/router.json5 /etc/zenoh/router.json5
USER 10001:10001
EXPOSE 7447
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
  CMD ["python", "-c", "import socket; socket.create_connection(('127.0.0.1', 7447), timeout=2).close()"]
STOPSIGNAL SIGTERM
ENTRYPOINT ["python", "-m", "deploy.router"]
CMD ["--config", "/etc/zenoh/router.json5"]
