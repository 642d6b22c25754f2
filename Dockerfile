# planlab: one image for the API, the Dask scheduler and the Dask workers.
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PLANLAB_DATA_DIR=/data NUMBA_CACHE_DIR=/tmp/numba
WORKDIR /app
COPY pyproject.toml README.md ./
COPY backend ./backend
COPY frontend ./frontend
COPY environments ./environments
RUN pip install ".[postgres]" && useradd --create-home planlab && mkdir -p /data /tmp/numba \
    && chown planlab /data /tmp/numba
USER planlab
EXPOSE 8000
CMD ["planlab", "api", "--host", "0.0.0.0", "--port", "8000"]
