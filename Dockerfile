# UR5 Studio as a service: dashboard + REST API on 8000, 3D scene (viser) on 8080.
#   docker build -t ur5studio .
#   docker run -p 8000:8000 -p 8080:8080 -v ur5data:/data ur5studio
# BASE_IMAGE: any Debian-based image with Python 3.11 as `python` and `pip` on PATH (the deploy
# test substitutes one built from Debian packages where the official image cannot be pulled).
ARG BASE_IMAGE=python:3.11-slim
FROM ${BASE_IMAGE} AS runtime

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    UR5_HOST=0.0.0.0 \
    UR5_PORT=8000 \
    UR5_SCENE_PORT=8080 \
    UR5_DATA_DIR=/data \
    UR5_STATIC_DIR=/app/static \
    UR5_GUIDE_DIR=/app/site

WORKDIR /app

# Pinocchio's wheels link the system OpenMP runtime (libgomp.so.1), which slim images lack.
# Unpinned on purpose: the version is whatever the base image's Debian release ships.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 \
    && rm -rf /var/lib/apt/lists/*

# Dependencies first, in their own layer: a code change does not reinstall them. The same
# step drops what a running service never reads (headers, CMake files, static libraries, the
# other robots of example-robot-data, plotly's Python figure classes): see docker/slim.py.
COPY docker/requirements.txt docker/slim.py /app/docker/
RUN python -m pip install --no-cache-dir -r /app/docker/requirements.txt \
    && python /app/docker/slim.py

# The guide (served at /guide/) is built in its own stage on the same dependencies, with the
# docs extra there only (constrained to the pinned versions above); the notebooks are not
# executed here (UR5_DOCS_EXECUTE=false: `make test` executes them), so they show no outputs.
FROM runtime AS guide
ENV UR5_DOCS_EXECUTE=false \
    NO_MKDOCS_2_WARNING=1
WORKDIR /src
COPY pyproject.toml README.md mkdocs.yml /src/
COPY ur5core /src/ur5core
COPY app /src/app
COPY tools /src/tools
COPY docs /src/docs
RUN python -m pip install --no-cache-dir -c /app/docker/requirements.txt "/src[docs]" \
    && mkdocs build --strict --site-dir /src/site

# Then the project itself (no dependency resolution: they are all above).
FROM runtime
COPY pyproject.toml README.md /app/
COPY ur5core /app/ur5core
COPY app /app/app
COPY static /app/static
COPY --from=guide /src/site /app/site
COPY docker/dask.yaml /etc/dask/ur5studio.yaml
RUN python -m pip install --no-cache-dir --no-deps /app \
    && groupadd --system --gid 10001 ur5 \
    && useradd --system --uid 10001 --gid 10001 --home-dir /data --shell /usr/sbin/nologin ur5 \
    && mkdir -p /data \
    && chown 10001:10001 /data

USER 10001:10001
VOLUME ["/data"]
EXPOSE 8000 8080

# Healthy when /api/health answers "status": "ok" ("degraded": the store or workers fail).
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import json, os, urllib.request; r = urllib.request.urlopen('http://127.0.0.1:' + os.environ.get('UR5_PORT', '8000') + '/api/health', timeout=4); raise SystemExit(json.load(r)['status'] != 'ok')"]

CMD ["ur5", "serve"]
