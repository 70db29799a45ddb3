# Kinefit in a container. The set-up is `make models`, the same command `make test` runs in CI
# (venv, `pip install --editable .`, then the pose models built from the package registry:
# the pinned MediaPipe wheel is downloaded from PyPI and converted), and CMD is `make run`'s
# command with HOST=0.0.0.0 DATA=/data (tests/app/test_docker.py checks both against the
# Makefile and lints this file with hadolint).
#   docker compose -f docker/compose.yaml up --build      (KINEFIT_TOKEN must be set)
FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# make runs the set-up; the wheels carry their libraries, except librealsense's (the realsense
# extra below), which loads the system's libusb and libudev
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends make libusb-1.0-0 libudev1 \
    && rm -rf /var/lib/apt/lists/*

RUN groupadd --gid 10001 kinefit \
    && useradd --create-home --uid 10001 --gid 10001 kinefit \
    && mkdir /app /data \
    && chown 10001:10001 /app /data

USER 10001:10001
WORKDIR /app
COPY --chown=10001:10001 pyproject.toml README.md Makefile ./
COPY --chown=10001:10001 pipeline ./pipeline
COPY --chown=10001:10001 app ./app
COPY --chown=10001:10001 static ./static
RUN make models
# `--source realsense [FILE]`: a recording in /data, or a camera passed in (compose.yaml);
# the extra's pin is pyproject.toml's; a layer of its own, so the models' layer stays cached
# hadolint ignore=DL3013,DL3059
RUN .venv/bin/pip install --editable '.[realsense]'

VOLUME ["/data"]
EXPOSE 8000 8081
HEALTHCHECK --interval=30s --timeout=5s --start-period=90s --retries=3 \
    CMD ["/app/.venv/bin/python", "-c", "import urllib.request as u; u.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"]
CMD ["/app/.venv/bin/kinefit", "serve", "--source", "sim", "--host", "0.0.0.0", "--data", "/data"]
