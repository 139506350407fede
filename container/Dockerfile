# agnav in a container: Debian 12 with the packages of container/install-deps.sh.
#
#   docker build -f container/Dockerfile -t agnav .
#   docker run --rm -v "$PWD:/work" agnav demo                 # the demo, into ./demo-data
#   docker run --rm -v "$PWD:/work" -e OPENAI_API_KEY agnav run configs/agenticnav.yaml
#
# The API key comes from the environment at run time (-e NAME); it is never
# baked into the image. `docker stop` sends SIGTERM: agnav commits the step
# in hand and exits 5, and the next `run` resumes.
FROM debian:12
COPY container/install-deps.sh /tmp/install-deps.sh
RUN bash /tmp/install-deps.sh --no-tests && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh
COPY . /opt/agnav/src
RUN cd /opt/agnav/src \
    && rm -rf build \
    && bash container/build.sh --no-tests \
    && install -m 0755 build/agnav /usr/local/bin/agnav \
    && mkdir -p /opt/agnav/share \
    && cp -r configs container /opt/agnav/share/ \
    && rm -rf build
WORKDIR /work
ENTRYPOINT ["agnav"]
CMD ["demo"]
