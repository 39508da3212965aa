# docker compose -f docker/compose.yaml up --build
#   the default: one node (API and workers) on an embedded SQLite file.
# docker compose -f docker/compose.yaml --profile scale up --build postgres api-a api-b worker
#   the `scale` profile: PostgreSQL, two API nodes (host ports 8081 and 8082) and three worker
#   nodes. Naming the services leaves the default node out; `--profile scale up` alone starts
#   it too, on its own SQLite file.

# What every node of the `scale` profile shares: the image, the database, the shutdown.
x-scale-node: &scale-node
  profiles: [scale]
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: wetclutch:latest
  depends_on:
    postgres:
      condition: service_healthy
  # Longer than the shutdown grace, so running jobs can finish or be given back cleanly.
  stop_grace_period: 40s
  restart: unless-stopped

x-scale-env: &scale-env
  WETCLUTCH_DATABASE: "postgres://wetclutch:${POSTGRES_PASSWORD:-wetclutch}@postgres:5432/wetclutch"
  WETCLUTCH_SHUTDOWN_GRACE_S: "30"
  WETCLUTCH_LOG: "info"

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
      # The container's address is not loopback, so without tokens the server refuses to
      # start; the port is published on the host's loopback only. Set WETCLUTCH_API_TOKENS
      # (and drop this) before publishing it further.
      WETCLUTCH_INSECURE_PUBLIC: "${WETCLUTCH_INSECURE_PUBLIC:-true}"
      WETCLUTCH_DATABASE: "sqlite:///data/wetclutch.db"
      WETCLUTCH_SHUTDOWN_GRACE_S: "30"
      WETCLUTCH_LOG: "info"
    volumes:
      - wetclutch-data:/data
    # Longer than the shutdown grace, so running jobs can finish or be released cleanly.
    stop_grace_period: 40s
    restart: unless-stopped

  # The `scale` profile. The password is for a local trial: set POSTGRES_PASSWORD (URL-safe
  # characters, since it is also part of the nodes' database URL) to change it.
  postgres:
    profiles: [scale]
    image: postgres:15
    environment:
      POSTGRES_USER: "wetclutch"
      POSTGRES_PASSWORD: "${POSTGRES_PASSWORD:-wetclutch}"
      POSTGRES_DB: "wetclutch"
    volumes:
      - wetclutch-postgres:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U wetclutch -d wetclutch"]
      interval: 2s
      timeout: 5s
      retries: 30
    restart: unless-stopped

  api-a:
    <<: *scale-node
    command: ["serve"]
    ports:
      - "127.0.0.1:8081:8080"
    environment:
      <<: *scale-env
      WETCLUTCH_LISTEN: "0.0.0.0:8080"
      WETCLUTCH_WORKERS: "0"
      # Published on the host's loopback only, like the default node. Before publishing these
      # ports to other hosts, give WETCLUTCH_API_TOKENS and remove this line.
      WETCLUTCH_INSECURE_PUBLIC: "true"

  api-b:
    <<: *scale-node
    command: ["serve"]
    ports:
      - "127.0.0.1:8082:8080"
    environment:
      <<: *scale-env
      WETCLUTCH_LISTEN: "0.0.0.0:8080"
      WETCLUTCH_WORKERS: "0"
      WETCLUTCH_INSECURE_PUBLIC: "true"

  worker:
    <<: *scale-node
    command: ["worker"]
    environment:
      <<: *scale-env
    deploy:
      replicas: 3

volumes:
  wetclutch-data:
  wetclutch-postgres:
