# The scalejam model and CLI (the explorer and its hardening come with later issues).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 \
    NUMBA_CACHE_DIR=/opt/scalejam/numba-cache

RUN useradd --create-home --uid 10001 scalejam
WORKDIR /opt/scalejam/src
COPY pyproject.toml README.md ./
COPY scalejam_core ./scalejam_core
COPY app ./app
COPY static ./static
# Install, then compile the kernel once so containers start warm; the cache is read-only at run.
RUN pip install . \
    && scalejam simulate bending-bent --steps 100 >/dev/null \
    && scalejam simulate tension --steps 100 >/dev/null \
    && chown -R scalejam /opt/scalejam/numba-cache

USER scalejam
ENTRYPOINT ["scalejam"]
CMD ["validate"]
