# rcnav job service image. Multi-stage: build and test on Debian 12 (the same scripts as a
# developer machine), then a slim runtime with only the shared libraries the binary links.
#
#   docker build -f docker/Dockerfile -t rcnav .          (from the repository root)
#   docker run --rm -p 8080:8080 -v rcnav-data:/data rcnav
#
# The build stage runs the whole test suite (unit tests, the curl smoke test and the headless
# Chromium test of the page); pass --build-arg RCNAV_SKIP_TESTS=1 to skip it.

# ---- build + test ---------------------------------------------------------------------------------
FROM debian:12 AS build
ARG RCNAV_SKIP_TESTS=0
# the sources live at /src in both stages: the binary finds the bundled environments, experiment
# presets and web page at the paths it was built with
WORKDIR /src
COPY scripts/setup.sh scripts/setup.sh
COPY web/package.json web/package-lock.json web/
RUN apt-get update -qq && bash scripts/setup.sh && rm -rf /var/lib/apt/lists/*
COPY . .
# a generic x86-64 build (the image may run on another CPU than the one that built it)
RUN rm -rf build && cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DRCNAV_MARCH=x86-64-v2 \
      -DRCNAV_BUILD_BENCH=OFF && cmake --build build -j "$(nproc)"
RUN if [ "$RCNAV_SKIP_TESTS" != "1" ]; then ctest --test-dir build --output-on-failure -j "$(nproc)"; fi

# ---- runtime ----------------------------------------------------------------------------------------
FROM debian:12-slim AS runtime
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      libopenblas0-pthread liblapacke libcholmod3 libsqlite3-0 libcpp-httplib0.11 zlib1g libssl3 \
      libbrotli1 libgomp1 ca-certificates curl \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --home /data --shell /usr/sbin/nologin rcnav \
    && mkdir -p /data && chown rcnav /data
COPY --from=build /src/build/server/rcnav /usr/local/bin/rcnav
COPY --from=build /src/simulator/environments /src/simulator/environments
COPY --from=build /src/experiments /src/experiments
COPY --from=build /src/web/index.html /src/web/app.js /src/web/style.css /src/web/
COPY --from=build /src/web/node_modules/plotly.js-dist-min/plotly.min.js /src/web/node_modules/plotly.js-dist-min/plotly.min.js
USER rcnav
VOLUME /data
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
# RCNAV_TOKEN (if set) is required as a bearer token on every route but /healthz
STOPSIGNAL SIGTERM
ENTRYPOINT ["rcnav", "serve", "--host", "0.0.0.0", "--port", "8080", "--data-dir", "/data", "--web-dir", "/src/web"]
CMD ["--workers", "1"]
