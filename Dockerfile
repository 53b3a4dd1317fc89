# The scalejam explorer for a shared lab server. Build: docker build -t scalejam .
# Run:   docker run -p 127.0.0.1:8080:8080 --memory 2g --pids-limit 256 \
#            -e SCALEJAM_TOKEN=choose-a-token scalejam
# Without SCALEJAM_TOKEN a random token is made up and printed with the URL (docker logs).
# Every `scalejam serve` in this image requires a token (SCALEJAM_REQUIRE_TOKEN=1 below), so a
# CMD given to `docker run` cannot drop it; only an explicit -e SCALEJAM_REQUIRE_TOKEN=0 can.
# Not yet pinned by digest: this was written without registry access, and a digest cannot be
# learned offline. Pin it where the image is built, with the digest from
#   docker buildx imagetools inspect python:3.11-slim --format '{{json .Manifest.Digest}}'
# as FROM python:3.11-slim@sha256:<that digest> (and refresh it with requirements/docker.lock).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    NUMBA_CACHE_DIR=/opt/scalejam/numba-cache \
    SCALEJAM_REQUIRE_TOKEN=1

RUN useradd --create-home --uid 10001 scalejam
WORKDIR /opt/scalejam/src
COPY requirements/docker.lock ./requirements/docker.lock
COPY pyproject.toml README.md ./
COPY scalejam_core ./scalejam_core
COPY app ./app

# replay-begin: .ci/docker_replay.py runs these install steps in a fresh venv (no Docker engine
# runs in CI), then smoke-tests the result.
# Exact versions with hashes (requirements/docker.lock, made by pip-compile); scalejam itself is
# built with the locked setuptools and wheel, and nothing else is fetched.
RUN pip install --require-hashes --no-deps -r requirements/docker.lock \
    && pip install --no-deps --no-build-isolation --no-index . \
    && pip check \
    && mkdir -p "$NUMBA_CACHE_DIR" \
    && scalejam simulate bending-bent --steps 100 >/dev/null \
    && scalejam simulate tension --steps 100 >/dev/null
# replay-end
RUN chown -R scalejam "$NUMBA_CACHE_DIR"

USER scalejam
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD python -c "import sys, urllib.request; r = urllib.request.urlopen('http://127.0.0.1:8080/healthz', timeout=4); sys.exit(0 if r.status == 200 else 1)"
ENTRYPOINT ["scalejam"]
CMD ["serve", "--host", "0.0.0.0", "--port", "8080", "--require-token"]
