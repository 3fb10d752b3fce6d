# The drillsim binary in a small image, for the cluster recipes of deploy/.
#   docker build -f deploy/Dockerfile -t drillsim:latest .
FROM rust:1.95-slim AS build
WORKDIR /src
COPY . .
RUN cargo install --locked --path crates/drillsim-cli --root /opt/drillsim

FROM debian:stable-slim
COPY --from=build /opt/drillsim/bin/drillsim /usr/local/bin/drillsim
ENTRYPOINT []
