# Router + N service replicas (zenoh client mode) + the simulator, on one Docker host.
#
#   CERT_KEY_MODE=0644 deploy/zenoh/make-certs.sh deploy/zenoh/certs   # once: dev CA + certs, readable by uid 10001
#   docker compose -f deploy/compose.yaml up --build --scale service=3
#   docker compose -f deploy/compose.yaml run --rm simulator   # a trial batch against the replicas
#
# The router is zenohd from the official eclipse/zenoh image, the release of the eclipse-zenoh
# in requirements.lock, running deploy/zenoh/router.json5. The replicas never listen on zenoh;
# they connect to the router over mutual TLS and the router spreads the robots' queries among
# them. HTTP: each replica publishes :8000 on a loopback port from 8000-8009 (put an HTTP load
# balancer in front for more). GRASP_AUTH_TOKEN in the shell (or an .env file) turns the HTTP
# bearer token on.
name: fuzzygrasp

services:
  zenoh-router:
    image: eclipse/zenoh:1.10.2
    # zenohd itself rather than the image's /entrypoint.sh wrapper (which only echoes and execs it).
    entrypoint: ["/zenohd"]
    command: ["-c", "/etc/zenoh/router.json5"]
    # zenohd handles no signal: as PID 1 it would ignore SIGTERM; docker's init forwards it.
    init: true
    user: "10001:10001"
    read_only: true
    cap_drop: ["ALL"]
    security_opt: ["no-new-privileges:true"]
    volumes:
      - ./zenoh/router.json5:/etc/zenoh/router.json5:ro
      - ./zenoh/certs:/etc/zenoh/certs:ro
    ports:
      - "7447:7447"
    # No Python in the image: busybox nc opens and closes a TCP connection to the listener.
    healthcheck:
      test: ["CMD", "nc", "-z", "-w", "2", "127.0.0.1", "7447"]
      interval: 10s
      timeout: 3s
      start_period: 10s
      retries: 3
    restart: unless-stopped

  service:
    build:
      context: ..
      dockerfile: deploy/docker/service.Dockerfile
    image: fuzzygrasp/service:0.1.0
    environment:
      GRASP_ZENOH_MODE: client
      GRASP_ZENOH_LISTEN: ""
      GRASP_ZENOH_CONNECT: tls/zenoh-router:7447
      GRASP_ZENOH_CONFIG: /etc/zenoh/service-client.json5
      GRASP_HTTP_HOST: 0.0.0.0
      GRASP_HTTP_PORT: "8000"
      GRASP_WORKERS: "2"
      GRASP_AUTH_TOKEN: ${GRASP_AUTH_TOKEN:-}
    volumes:
      - ./zenoh/service-client.json5:/etc/zenoh/service-client.json5:ro
      - ./zenoh/certs:/etc/zenoh/certs:ro
    ports:
      - "127.0.0.1:8000-8009:8000"
    depends_on:
      zenoh-router:
        condition: service_healthy
    deploy:
      replicas: 3
      resources:
        limits:
          cpus: "2"
          memory: 2g
    restart: unless-stopped

  simulator:
    build:
      context: ..
      dockerfile: deploy/docker/simulator.Dockerfile
    image: fuzzygrasp/simulator:0.1.0
    command:
      - trials
      - --transport
      - zenoh
      - --service
      - zenoh://tls/zenoh-router:7447?mode=client&config=/etc/zenoh/robot-client.json5
      - --trials
      - "10"
      - --json
      - /home/grasp/out/trials.json
    volumes:
      - ./zenoh/robot-client.json5:/etc/zenoh/robot-client.json5:ro
      - ./zenoh/certs:/etc/zenoh/certs:ro
      - sim-out:/home/grasp/out
    depends_on:
      zenoh-router:
        condition: service_healthy
      service:
        condition: service_healthy
    profiles: ["sim"]

volumes:
  sim-out: {}
