# One image for every role: `toonwater serve` (API node) and `toonwater worker`.
# Build from the repository root: docker build -f deploy/Dockerfile -t toonwater .
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked -p toonwater && strip target/release/toonwater

FROM debian:bookworm-slim
RUN apt-get update && apt-get install -y --no-install-recommends ca-certificates \
    && rm -rf /var/lib/apt/lists/* && useradd --system --uid 10001 toonwater
COPY --from=build /src/target/release/toonwater /usr/local/bin/toonwater
USER toonwater
ENV TOONWATER_DATA_DIR=/tmp/toonwater-data
EXPOSE 8080
ENTRYPOINT ["toonwater"]
CMD ["serve", "--addr", "0.0.0.0:8080"]
