# docker compose -f docker/compose.yaml up --build
services:
  wetclutch:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: wetclutch:latest
    ports:
      # Published on the host's loopback only; put a reverse proxy in front for other hosts.
      - "127.0.0.1:8080:8080"
    environment:
      WETCLUTCH_LISTEN: "0.0.0.0:8080"
      WETCLUTCH_DATABASE: "sqlite:///data/wetclutch.db"
      WETCLUTCH_SHUTDOWN_GRACE_S: "30"
      WETCLUTCH_LOG: "info"
    volumes:
      - wetclutch-data:/data
    # Longer than the shutdown grace, so running jobs can finish or be released cleanly.
    stop_grace_period: 40s
    restart: unless-stopped

volumes:
  wetclutch-data:
