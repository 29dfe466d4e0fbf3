# reacher-agent: headless training on the Reacher stand-in or a mounted Linux Unity build.
#
#   docker build -t reacher-agent .                                   # CPU torch
#   docker build -t reacher-agent --build-arg WHEELHOUSE=wheelhouse .  # offline (see README)
#   docker run --rm -v "$PWD/results:/results" reacher-agent --episodes 5
#   docker run -d --restart on-failure -v "$PWD/results:/results" reacher-agent \
#       --run-id job --resume auto        # the one command for a container that restarts
#
# BASE_IMAGE: any Debian-like image with Python 3.11 and its venv module.
ARG BASE_IMAGE=python:3.11-slim-bookworm

FROM ${BASE_IMAGE} AS build
# TORCH_INDEX: where torch comes from. The default is PyTorch's CPU index; for CUDA use e.g.
# --build-arg TORCH_INDEX=https://download.pytorch.org/whl/cu126 (and run with --gpus all).
ARG TORCH_INDEX=https://download.pytorch.org/whl/cpu
# WHEELHOUSE: a folder of wheels in the build context (scripts/make_wheelhouse.sh); when set,
# nothing is downloaded while building (air-gapped hosts: no registry, no torch index).
ARG WHEELHOUSE=""
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
COPY . .
# Versions are pinned by constraints.txt, the same file the README's setup uses.
# hadolint ignore=DL3013,DL3042
RUN python3 -m venv /opt/venv \
    && if [ -n "$WHEELHOUSE" ]; then \
        /opt/venv/bin/pip install --no-index --find-links "$WHEELHOUSE" -c constraints.txt . ; \
    else \
        /opt/venv/bin/pip install --extra-index-url "$TORCH_INDEX" -c constraints.txt . ; \
    fi

FROM ${BASE_IMAGE}
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PATH=/opt/venv/bin:$PATH
RUN useradd --create-home --uid 1000 --shell /usr/sbin/nologin reacher \
    && mkdir -p /results /env \
    && chown reacher:reacher /results
COPY --from=build /opt/venv /opt/venv
COPY configs /opt/reacher-agent/configs
RUN reacher-train --help > /dev/null

USER 1000:1000
WORKDIR /home/reacher
VOLUME ["/results"]
# the Rerun web viewer and its data, for --rerun serve --set rerun.bind=0.0.0.0
EXPOSE 9090 9876
ENTRYPOINT ["reacher-train", "--results-dir", "/results"]
