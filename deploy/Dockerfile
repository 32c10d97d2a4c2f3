# The swarmcast image the Kubernetes Indexed Job (deploy/kubernetes) runs:
# a release build on Debian bookworm, the binary on a runtime image with
# the shared libraries it links (OpenVDB 10, TBB, Imath and theirs).
#   docker build -f deploy/Dockerfile -t swarmcast:0.1.0 .
FROM debian:bookworm AS build
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
      curl ca-certificates g++ cmake ninja-build pkg-config \
      libtbb-dev libopenvdb-dev libboost-dev nodejs npm >/dev/null
RUN curl -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal --default-toolchain stable
ENV PATH=/root/.cargo/bin:$PATH
WORKDIR /src
COPY . .
# build.rs bundles report.html's viewer from web/'s npm packages.
RUN cd web && npm ci --no-audit --no-fund --loglevel=error
# build.rs builds Manifold from its source distribution on PyPI.
RUN scripts/fetch-manifold
RUN cargo build --release --locked --bin swarmcast

FROM debian:bookworm-slim
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libopenvdb10.0 >/dev/null \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/swarmcast /usr/local/bin/swarmcast
ENTRYPOINT ["swarmcast"]
