# Detour: the path-planning service (HTTP on 8000, Zenoh on 7447), as a small non-root image.
#
# The build stage builds every wheel itself — the project's (compiling its C++ kernel, where the
# source has one) and its dependencies' — and installs them into /opt/detour; the runtime stage
# takes only that venv: no compiler, no pip, no source. From a clean clone:
#
#   docker build -t detour .          # packages from the index pip is configured with
#   podman build --format docker --build-arg BASE_IMAGE=localhost/detour-base:py311 -t detour .
#
# Offline: where ./wheelhouse holds wheels (scripts/container-smoke makes it; see docs/deploy.md),
# pip takes packages from it only and reaches no index. BASE_IMAGE is any Debian-like image with
# Python 3.11 and its venv module (the official slim image, or the smoke script's debootstrap one).
ARG BASE_IMAGE=python:3.11-slim-bookworm

# ---- build: wheels of the project and its dependencies, installed into /opt/detour -------------
FROM ${BASE_IMAGE} AS build

# A C++17 compiler for the kernel (nanobind, built by scikit-build-core; cmake and ninja come as
# wheels through its build requirements) and for any dependency without a wheel for this platform;
# Python's headers where the base image has none (Debian's python3; the official image ships them).
# Unpinned: the base image's release pins them, and this stage is thrown away.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends g++ \
    && if [ ! -f "$(python3 -c 'import sysconfig; print(sysconfig.get_paths()["include"])')/Python.h" ]; then \
        apt-get install -y --no-install-recommends python3-dev; fi \
    && rm -rf /var/lib/apt/lists/*

ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /src
# The build context is an allowlist (.dockerignore): metadata, the packages, the kernel's sources
# where there are some, the bundled examples and the wheelhouse where there is one.
COPY . .

# `pip wheel .` builds the project's wheel and collects (or builds) every dependency's into /dist;
# the install then takes /dist only. The wheel carries the examples (share/detour/examples). pip
# and setuptools leave the venv afterwards, and so do the dependencies' own test suites.
RUN if ls wheelhouse/*.whl >/dev/null 2>&1; then \
        export PIP_NO_INDEX=1 PIP_FIND_LINKS=/src/wheelhouse; fi \
    && python3 -m venv /opt/detour \
    && /opt/detour/bin/pip wheel --wheel-dir /dist . \
    && /opt/detour/bin/pip install --no-index --find-links /dist detour \
    && /opt/detour/bin/python -m pip uninstall --yes --quiet pip setuptools \
    && find /opt/detour -type d -name tests -prune -exec rm -rf {} + \
    && /opt/detour/bin/python -c "import planner, schemas, service.app" \
    && test -f /opt/detour/share/detour/examples/paper-static.json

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
