# Detour: the path-planning service (HTTP on 8000, Zenoh on 7447), as a small non-root image.
#
# Hermetic build: every Python package comes from ./wheelhouse (made on the host by
# scripts/container-smoke, or by hand — see docs/deploy.md); the build never reaches an index.
#
#   podman build --format docker --build-arg BASE_IMAGE=localhost/detour-base:py311 -t detour .
#   docker build -t detour .          # where a Docker engine and python:3.11-slim-bookworm are at hand
#
# BASE_IMAGE is any Debian-like image with Python 3.11 and its venv module (the official slim image,
# or the debootstrap image the smoke script makes).
ARG BASE_IMAGE=python:3.11-slim-bookworm

# ---- build: a wheel of the project, installed with its dependencies into /opt/detour -------------
FROM ${BASE_IMAGE} AS build

ENV PIP_NO_INDEX=1 \
    PIP_FIND_LINKS=/wheels \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /src
COPY wheelhouse/ /wheels/
# README.md is optional here (the glob), so the build does not depend on the docs being written.
COPY pyproject.toml README.md* ./
COPY planner/ planner/
COPY schemas/ schemas/
COPY service/ service/

# The wheel's build backend (setuptools) comes from /wheels too: PIP_* reach pip's isolated build.
# pip and setuptools leave the venv afterwards, and so do the dependencies' own test suites: the
# runtime image holds no installer, no compiler and no tests.
RUN python3 -m venv /opt/detour \
    && /opt/detour/bin/pip wheel --no-cache-dir --no-deps --wheel-dir /dist . \
    && /opt/detour/bin/pip install --no-cache-dir /dist/detour-*.whl \
    && /opt/detour/bin/python -m pip uninstall --yes --quiet pip setuptools \
    && find /opt/detour -type d -name tests -prune -exec rm -rf {} + \
    && /opt/detour/bin/python -c "import planner, schemas, service.app"

# ---- runtime: the base image plus the venv, run as an unprivileged user -------------------------
FROM ${BASE_IMAGE} AS runtime

# A fixed numeric uid/gid (outside the system range, so no host account shares it), so that
# Kubernetes' runAsNonRoot can check it without a passwd lookup.
RUN groupadd --gid 10001 detour \
    && useradd --uid 10001 --gid detour --no-create-home --home-dir /nonexistent \
       --shell /usr/sbin/nologin detour

COPY --from=build /opt/detour /opt/detour

# Inside a container the service listens on every interface (a bare-metal run keeps the loopback
# defaults of service/settings.py); publish or firewall the ports on the outside.
ENV PATH=/opt/detour/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    DETOUR_HOST=0.0.0.0 \
    DETOUR_PORT=8000 \
    DETOUR_ZENOH__ENABLED=true \
    DETOUR_ZENOH__LISTEN=tcp/0.0.0.0:7447

USER 10001:10001
EXPOSE 8000 7447

# No curl in a slim image: the venv's Python asks /healthz on whatever port the service was told.
HEALTHCHECK --interval=15s --timeout=3s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/healthz' % os.environ.get('DETOUR_PORT', '8000'), timeout=2)"]

# uvicorn (PID 1 here) handles SIGTERM itself: it stops accepting, drains in-flight requests and
# runs the app's shutdown, which closes the Zenoh session.
STOPSIGNAL SIGTERM
ENTRYPOINT ["detour", "serve"]
