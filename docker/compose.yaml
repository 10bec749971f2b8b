# docker compose -f docker/compose.yaml up --build      (from the repository root)
# The page is then at http://127.0.0.1:8080/ ; jobs, datasets and models live in the rcnav-data volume.
services:
  rcnav:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: rcnav:latest
    # published on the host's loopback only; remove "127.0.0.1:" to expose it (then set a token)
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - rcnav-data:/data
    environment:
      RCNAV_TOKEN: ${RCNAV_TOKEN:-}
    command: ["--workers", "1", "--grace", "30"]
    stop_grace_period: 40s
    restart: unless-stopped
volumes:
  rcnav-data:
