# tracevol serve in a container. Build from the repository root:
#   docker build -f docker/Dockerfile -t tracevol .
# Every package comes from docker/deps.txt through docker/install-deps.sh (the `build` role in
# the first stage, only the `runtime` role in the image); tests/docker/check_image_deps.sh
# checks that this stays so and that the runtime role covers what the binary loads.

# ---- build ------------------------------------------------------------------------------------
FROM debian:12 AS build
# The dependency list first, so that a source change does not reinstall the packages.
COPY docker/deps.txt docker/install-deps.sh /src/docker/
RUN bash /src/docker/install-deps.sh build
COPY . /src
RUN cmake -S /src -B /build -DCMAKE_BUILD_TYPE=Release -DTRACEVOL_BUILD_TESTS=OFF \
 && cmake --build /build -j "$(nproc)" \
 && install -D -m 0755 /build/tracevol /out/usr/local/bin/tracevol \
 && install -D -m 0644 -t /out/usr/local/lib/tracevol \
        /build/libtracevol_image_oiio.so /build/libtracevol_image_oiio.so.libs \
        /build/libtracevol_video_ffmpeg.so

# ---- runtime ----------------------------------------------------------------------------------
FROM debian:12-slim
COPY docker/deps.txt docker/install-deps.sh /opt/tracevol/docker/
RUN bash /opt/tracevol/docker/install-deps.sh runtime \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /out/usr/local/bin/tracevol /usr/local/bin/tracevol
# The image module (OpenImageIO), opened on first use, and the video module (FFmpeg), opened to
# write a video: both from ../lib/tracevol beside the binary.
COPY --from=build /out/usr/local/lib/tracevol/ /usr/local/lib/tracevol/

# Job state (SQLite, job folders, the cache) lives on a volume owned by an unprivileged user;
# the volume is declared after the chown so that a new named volume starts with that owner.
# A fixed uid, so that a mounted token file or a bind-mounted data folder can be given to it.
RUN groupadd --gid 10001 tracevol \
 && useradd --uid 10001 --gid tracevol --no-create-home --home-dir /var/lib/tracevol \
        --shell /usr/sbin/nologin tracevol \
 && install -d -o tracevol -g tracevol -m 0750 /var/lib/tracevol
VOLUME /var/lib/tracevol

# With `--gpus all` the NVIDIA container toolkit mounts the driver's user-space libraries for
# these capabilities: `graphics` brings libEGL_nvidia and its glvnd vendor file
# (/usr/share/glvnd/egl_vendor.d/10_nvidia.json), so the EGL device platform finds the GPU.
# Without a GPU, Mesa's llvmpipe (surfaceless EGL, then OSMesa) renders on the CPU.
ENV NVIDIA_VISIBLE_DEVICES=all \
    NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility

USER tracevol
WORKDIR /var/lib/tracevol
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
    CMD curl -fsS -o /dev/null http://127.0.0.1:8080/healthz || exit 1
# Extra arguments to `docker run IMAGE ...` are appended: --workers 4 --token-file ...
ENTRYPOINT ["tracevol", "serve", "--host", "0.0.0.0", "--port", "8080", "--data-dir", "/var/lib/tracevol"]
CMD []
