# fluentpick images for a lab with internet access (Docker Hub reachable):
#
#   docker build -f docker/Dockerfile -t fluentpick:latest .                 # the nodes
#   docker build -f docker/Dockerfile --target spy -t fluentpick-spy:latest .  # lcm-spy
#
# Run from the repository root. A machine that reaches only the Debian archive builds the same
# runtime with docker/base-image.sh and docker/Dockerfile.offline (docs/LAB.md).
#
# hadolint DL3008 (pin apt package versions) is ignored at each apt-get: the packages come from
# the Debian release the stage is based on, whose point releases replace old versions, so a pin
# would break the build instead of making it reproducible. The base image tag is the pin.

ARG RUST_VERSION=1.95
ARG DEBIAN_RELEASE=bookworm

FROM rust:${RUST_VERSION}-slim-${DEBIAN_RELEASE} AS builder
# libudev-dev + pkg-config: gilrs (the `gamepad` feature); g++: Ruckig.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends pkg-config libudev-dev g++ \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cargo build --release --locked -p fluentpick --features gamepad,franka \
    && install -D target/release/fluentpick /out/fluentpick

# The type jar lcm-spy loads, made by the official lcm-gen (as lcmtypes/spy.sh does).
FROM debian:${DEBIAN_RELEASE}-slim AS spy-types
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3-venv default-jdk-headless libglib2.0-0 \
    && rm -rf /var/lib/apt/lists/*
RUN python3 -m venv /opt/lcm && /opt/lcm/bin/pip install --no-cache-dir lcm==1.5.3
COPY lcmtypes /src/lcmtypes
RUN FLUENTPICK_VENV=/opt/lcm /src/lcmtypes/spy.sh --build-only --jar /out/fluentpick-types.jar

FROM debian:${DEBIAN_RELEASE}-slim AS runtime
# libudev1: gilrs enumerates pads through udev at run time.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends libudev1 \
    && rm -rf /var/lib/apt/lists/* \
    && groupadd --system --gid 10001 fluentpick \
    && useradd --system --uid 10001 --gid 10001 --home-dir /fluentpick --no-create-home fluentpick \
    && install -d -o fluentpick -g fluentpick /fluentpick /fluentpick/out/policies /fluentpick/logs
COPY --from=builder /out/fluentpick /usr/local/bin/fluentpick
COPY config /fluentpick/config
WORKDIR /fluentpick
USER 10001:10001
ENTRYPOINT ["fluentpick"]
CMD ["--help"]

# lcm-spy with fluentpick's types: a Swing window on the host's X server (compose profile `spy`).
FROM debian:${DEBIAN_RELEASE}-slim AS spy
# default-jre (not -headless): lcm-spy is a GUI and needs AWT's X11 libraries.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3-venv default-jre libglib2.0-0 \
    && rm -rf /var/lib/apt/lists/* \
    && groupadd --system --gid 10001 fluentpick \
    && useradd --system --uid 10001 --gid 10001 --no-create-home fluentpick
RUN python3 -m venv /opt/lcm && /opt/lcm/bin/pip install --no-cache-dir lcm==1.5.3
COPY --from=spy-types /out/fluentpick-types.jar /opt/fluentpick-types.jar
ENV CLASSPATH=/opt/fluentpick-types.jar
USER 10001:10001
ENTRYPOINT ["/bin/sh", "-c", "exec /opt/lcm/bin/lcm-spy --lcm-url=\"$LCM_DEFAULT_URL\""]
