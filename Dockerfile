# One image for the three roles of docker-compose.yml: dask scheduler, dask worker, API.
FROM python:3.11-slim
WORKDIR /app
COPY pyproject.toml README.md ./
COPY core core
COPY workers workers
COPY service service
COPY api api
COPY examples examples
RUN pip install --no-cache-dir . \
 && useradd --create-home jettison \
 && mkdir -p /data && chown jettison /data
USER jettison
ENV JETTISON_DATA_DIR=/data \
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
EXPOSE 8000 8786
CMD ["jettison", "serve", "--host", "0.0.0.0", "--port", "8000"]
