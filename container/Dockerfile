# agnav in a container, built in two stages: the first compiles agnav and its
# Python module with every -dev package of container/install-deps.sh; the
# second is a plain Debian 12 with only the runtime libraries those two
# binaries load (container/runtime-packages.sh lists them), Python with
# numpy, the agnav binary, the `agnav` Python package, and configs/.
#
#   docker build -f container/Dockerfile -t agnav .
#   docker run --rm -v "$PWD:/work" agnav demo                 # the demo, into ./demo-data
#   docker run --rm -v "$PWD:/work" -e OPENAI_API_KEY agnav run configs/agenticnav.yaml
#   docker run --rm --entrypoint python3 agnav -c "import agnav; print(agnav.__version__)"
#
# With podman over a local Debian image (no registry needed):
#   debootstrap --variant=minbase bookworm DIR http://deb.debian.org/debian
#   tar -C DIR -c . | podman import - localhost/debian:12
#   podman build --isolation chroot --build-arg BASE=localhost/debian:12 \
#     -f container/Dockerfile -t agnav .
#
# The API key comes from the environment at run time (-e NAME); it is never
# baked into the image. `docker stop` sends SIGTERM: agnav commits the step
# in hand and exits 5, and the next `run` resumes.
ARG BASE=debian:12

FROM ${BASE} AS build
COPY container/install-deps.sh /tmp/install-deps.sh
RUN bash /tmp/install-deps.sh --no-tests
COPY . /opt/agnav/src
WORKDIR /opt/agnav/src
# The Python package is installed by pip from the module CMake just built
# (AGNAV_BUILD_DIR), into /stage, which the runtime stage copies whole.
RUN rm -rf build \
    && bash container/build.sh --no-tests \
    && install -D -m 0755 build/agnav /stage/usr/local/bin/agnav \
    && mkdir -p /stage/opt/agnav/share \
    && cp -r configs docs /stage/opt/agnav/share/ \
    && AGNAV_BUILD_DIR=$PWD/build python3 -m pip install --no-build-isolation --no-index \
       --no-deps --break-system-packages --root /stage ./python \
    && bash container/runtime-packages.sh build/agnav build/python/agnav/_agnav*.so \
       > /stage/opt/agnav/share/runtime-packages.txt

FROM ${BASE}
COPY --from=build /stage/opt/agnav/share/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update -qq \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
       $(cat /tmp/runtime-packages.txt) python3 python3-numpy ca-certificates \
    && apt-get clean && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt
COPY --from=build /stage/ /
RUN agnav --version && python3 -c "import agnav, agnav.vlnce; print('agnav', agnav.__version__)"
ENV LC_ALL=C.UTF-8
WORKDIR /work
ENTRYPOINT ["agnav"]
CMD ["demo"]
