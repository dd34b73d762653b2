# handkin as a service, its data in a named volume:
#   HANDKIN_COMMIT=$(git rev-parse --short=12 HEAD) docker compose -f docker/compose.yaml build
#   docker compose -f docker/compose.yaml up -d
#   docker compose -f docker/compose.yaml run --rm -T handkin user add alice --admin  # the token
#   open http://localhost:8080/ (the web form) or use the API with that token
# `docker compose stop` sends SIGTERM: running jobs are handed back to the queue and resume at
# the next start.
services:
  handkin:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:
        HANDKIN_COMMIT: ${HANDKIN_COMMIT:-unknown}  # what handkin --version names
    image: handkin
    command: ["serve", "--listen", "0.0.0.0:8080"]
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - handkin-data:/data
    healthcheck:
      # A string (CMD-SHELL): the form Docker Compose and podman-compose both read. bash's
      # /dev/tcp, as the image holds no curl.
      test: >-
        bash -c 'exec 3<>/dev/tcp/127.0.0.1/8080 &&
        printf "GET /healthz HTTP/1.0\r\n\r\n" >&3 && head -1 <&3 | grep -q " 200 "'
      interval: 30s
      timeout: 5s
      start_period: 10s
      retries: 3
    stop_signal: SIGTERM
    stop_grace_period: 60s
    restart: unless-stopped
volumes:
  handkin-data:
