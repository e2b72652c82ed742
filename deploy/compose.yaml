# A farm on one Docker host: PostgreSQL, MinIO (S3), one API node, three workers.
#   docker compose -f deploy/compose.yaml up --build --scale worker=3
#   toonwater token alice admin >> deploy/tokens   # before `up`: the API node needs tokens off loopback
# Then: curl -H "Authorization: Bearer $TOKEN" localhost:8080/v1/workers
services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: toonwater
      POSTGRES_PASSWORD: toonwater
      POSTGRES_DB: toonwater
    volumes: [pgdata:/var/lib/postgresql/data]
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "toonwater"]
      interval: 2s
      retries: 30
  minio:
    image: minio/minio
    command: server /data
    environment:
      MINIO_ROOT_USER: toonwater
      MINIO_ROOT_PASSWORD: toonwater-secret
    volumes: [objects:/data]
  bucket:
    image: minio/mc
    depends_on: [minio]
    entrypoint: ["sh", "-c", "until mc alias set m http://minio:9000 toonwater toonwater-secret; do sleep 1; done; mc mb -p m/toonwater"]
  api:
    build: { context: .., dockerfile: deploy/Dockerfile }
    command: ["serve", "--addr", "0.0.0.0:8080", "--tokens", "/etc/toonwater/tokens", "--node-name", "api-1"]
    ports: ["8080:8080"]
    volumes: ["./tokens:/etc/toonwater/tokens:ro"]
    environment: &farm
      TOONWATER_DATABASE_URL: postgres://toonwater:toonwater@postgres/toonwater
      TOONWATER_STORE_URL: s3://toonwater/farm
      AWS_ENDPOINT_URL: http://minio:9000
      AWS_ALLOW_HTTP: "true"
      AWS_ACCESS_KEY_ID: toonwater
      AWS_SECRET_ACCESS_KEY: toonwater-secret
      AWS_REGION: us-east-1
    depends_on:
      postgres: { condition: service_healthy }
      bucket: { condition: service_completed_successfully }
  worker:
    build: { context: .., dockerfile: deploy/Dockerfile }
    command: ["worker"]
    environment: *farm
    restart: always
    depends_on:
      postgres: { condition: service_healthy }
      bucket: { condition: service_completed_successfully }
volumes:
  pgdata: {}
  objects: {}
