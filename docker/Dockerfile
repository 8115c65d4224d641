# unrep built from the sources in a container, from the repository root:
#   docker build -f docker/Dockerfile -t unrep:dev .
# It needs a Rust image (rust:1.95-slim) from a registry. Without one, as on
# many lab networks and on this project's machines, docker/image.sh builds
# the image from a prebuilt binary instead (docker/README.md); that is the
# image tests/containers.rs runs.
FROM rust:1.95-slim AS build
WORKDIR /src
COPY . .
RUN cargo build --release --bin unrep

FROM debian:bookworm-slim
COPY --from=build /src/target/release/unrep /usr/local/bin/unrep
COPY config /opt/unrep/config
# Never a secret in an image: .dockerignore keeps the credentials out of
# the context, and this removes any that came another way.
RUN find /opt/unrep/config -type d -name certs -prune -exec rm -rf {} + \
 && mkdir -p /out && chown 65532:65532 /out
USER 65532:65532
WORKDIR /opt/unrep
ENTRYPOINT ["unrep"]
CMD ["--help"]
