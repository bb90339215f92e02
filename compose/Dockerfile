# The floe image: FROM scratch, no registry needed. The build context is staged by
# compose/build.sh: rootfs/ holds the host-built release `floe` binary, exactly the shared
# libraries `ldd` lists for it (libc, libm, libgcc_s, the dynamic loader), the scenario files
# and the Zenoh configs of compose/. Nothing else: no shell, no package manager.
# One image, one command per service (compose/docker-compose.yml).
FROM scratch
COPY rootfs/ /
WORKDIR /
ENTRYPOINT ["/usr/bin/floe"]
CMD ["--help"]
