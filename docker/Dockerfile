# handkin on Debian 12, built from the same package list as CI (scripts/install-deps.sh).
#   docker build --build-arg HANDKIN_COMMIT=$(git rev-parse --short=12 HEAD) \
#     -f docker/Dockerfile -t handkin .
#   docker run --rm --user "$(id -u):$(id -g)" -v "$PWD/out:/out" handkin \
#     phantom --out /out/phantom --postures 10
#   docker compose -f docker/compose.yaml up    (the service, data in a named volume)
# podman builds it the same way (podman build --format docker, to keep the HEALTHCHECK).
# scripts/container-check.sh builds the runtime stage, puts a binary built outside into it
# and drives the container through the API; --full builds all of this file.
FROM debian:12 AS build
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN /src/scripts/install-deps.sh
COPY . /src
# The commit handkin --version names (the build context has no .git).
ARG HANDKIN_COMMIT=unknown
# npm (three.js for the viewer) trusts the system's CA store as apt and curl do: a build
# behind a TLS-inspecting proxy adds the proxy's CA to /usr/local/share/ca-certificates.
RUN rm -rf /src/build && NODE_EXTRA_CA_CERTS=/etc/ssl/certs/ca-certificates.crt \
    HANDKIN_COMMIT="$HANDKIN_COMMIT" /src/scripts/build.sh handkin \
    && strip --strip-debug /src/build/server/handkin

# The runtime libraries only (on the slim image: no documentation or locales), and a user of
# its own: the service never runs as root.
FROM debian:12-slim AS runtime
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libceres3 libnifti2-2 libznz3 libteem2 libzip4 libspdlog1.10 libfmt9 libdeflate0 libsqlite3-0 libssl3 \
      libpugixml1v5 libopenvdb10.0 libtbb12 libimath-3-1-29 libmeshoptimizer2d \
    && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin /var/cache/apt/archives/*.deb /var/log/apt \
    && useradd --system --uid 10001 --user-group --home-dir /data --shell /usr/sbin/nologin handkin \
    && mkdir -p /data && chown handkin:handkin /data
# handkin serve and handkin user add use /data without --data.
ENV HANDKIN_DATA=/data
VOLUME /data
EXPOSE 8080
# bash's /dev/tcp: the image holds no curl.
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 CMD ["bash", "-c", \
  "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && head -1 <&3 | grep -q ' 200 '"]
USER handkin
WORKDIR /data
ENTRYPOINT ["handkin"]
CMD ["serve", "--listen", "0.0.0.0:8080", "--data", "/data"]

# The image: the runtime stage around the binary of the build stage.
FROM runtime
COPY --from=build /src/build/server/handkin /usr/local/bin/handkin
