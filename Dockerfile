# One image for the three roles of docker-compose.yml: dask scheduler, dask worker, API.
# Stage 1 builds the wheel from the checkout; stage 2 installs only that wheel, as a user would
# (tests/test_install.py runs these two RUN commands the same way, without Docker).
FROM python:3.11-slim AS build
WORKDIR /src
COPY . .
RUN pip install --no-cache-dir build && python -m build --wheel --outdir /wheels .

FROM python:3.11-slim
COPY --from=build /wheels /wheels
RUN pip install --no-cache-dir /wheels/*.whl && rm -rf /wheels \
 && useradd --create-home jettison \
 && mkdir -p /data && chown jettison /data
USER jettison
WORKDIR /home/jettison
ENV JETTISON_DATA_DIR=/data \
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
# the engine's kernel compiled into the image user's cache: every container starts with it
RUN jettison warmup
EXPOSE 8000 8786
CMD ["jettison", "serve", "--host", "0.0.0.0", "--port", "8000"]
