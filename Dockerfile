# clot-fenicsx on Debian's FEniCSx stack. The Debian release is a build argument:
#   docker build -t clot-fenicsx .                                  # Debian 12, dolfinx 0.5.2
#   docker build --build-arg DEBIAN_RELEASE=13 -t clot-fenicsx:13 .  # Debian 13, dolfinx 0.9.0
#   docker run --rm clot-fenicsx --help
# (podman: the same with `podman build --isolation chroot --network host`.)
# The system packages are installed before the source is copied, so that an edit of the
# source does not reinstall them; the JIT cache is warmed during the build (the material
# point and a quick demo), so that a container's first run compiles nothing.
ARG DEBIAN_RELEASE=12
FROM debian:${DEBIAN_RELEASE}

RUN apt-get update -qq \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
       ca-certificates git \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/clot-fenicsx
# 1. system packages: only the set-up script is needed for them
COPY scripts/setup.sh scripts/setup.sh
RUN bash scripts/setup.sh --apt-only && rm -rf /var/lib/apt/lists/*

# 2. the source, the venv and a warm JIT cache
COPY . .
ENV OMPI_ALLOW_RUN_AS_ROOT=1 \
    OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    CLOT_FENICSX_JIT_CACHE=/opt/clot-fenicsx/.jit-cache \
    VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow \
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
RUN bash scripts/setup.sh && rm -rf /root/.cache/pip \
    && .venv/bin/clot-fenicsx material-point --preset middle --case undrained \
       --stretch-rate 0.0025 --stretch-max 3 --out /tmp/warm.csv \
    && .venv/bin/clot-fenicsx demo plate-hole --quick --out /tmp/warm-demo \
    && rm -rf /tmp/warm.csv /tmp/warm-demo

ENTRYPOINT ["/opt/clot-fenicsx/.venv/bin/clot-fenicsx"]
CMD ["--help"]
