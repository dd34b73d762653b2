# handkin as a service: `docker compose -f docker/compose.yaml up --build`, then create a user
# with `docker compose -f docker/compose.yaml exec handkin handkin user add NAME --data /data`
# and open http://localhost:8080/ (the web form) with the token it prints.
services:
  handkin:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: handkin
    command: ["serve", "--listen", "0.0.0.0:8080", "--data", "/data"]
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - handkin-data:/data
    stop_signal: SIGTERM
    stop_grace_period: 60s
    restart: unless-stopped
volumes:
  handkin-data:
