# handkin on Debian 12, built from the same package list as CI (scripts/install-deps.sh).
# The runtime stage's package list is checked without Docker by scripts/docker-runtime-check.sh.
#   docker build -f docker/Dockerfile -t handkin .
#   docker run --rm -v "$PWD/out:/out" handkin phantom --out /out/phantom --postures 10
#   docker compose -f docker/compose.yaml up    (the service, data in a named volume)
FROM debian:12 AS build
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN /src/scripts/install-deps.sh
COPY . /src
RUN rm -rf /src/build && /src/scripts/build.sh handkin

FROM debian:12
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libceres3 libnifti2-2 libznz3 libteem2 libzip4 libspdlog1.10 libfmt9 libdeflate0 libsqlite3-0 libssl3 \
      libpugixml1v5 libopenvdb10.0 libtbb12 libimath-3-1-29 libmeshoptimizer2d \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/server/handkin /usr/local/bin/handkin
EXPOSE 8080
ENTRYPOINT ["handkin"]
CMD ["serve", "--listen", "0.0.0.0:8080", "--data", "/data"]
