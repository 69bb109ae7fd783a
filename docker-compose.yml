# Jettison: a dask scheduler, scalable dask workers and the API sharing one data volume.
#   JETTISON_API_TOKEN=... docker compose up --scale worker=4
# dask's housekeeping quieted as workers.cluster.QUIET does for the local cluster (profiler off,
# slower ticks and monitors): at the defaults it took 11 % of a core from an idle two-worker cluster
x-dask-quiet: &dask-quiet
  DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED: "False"
  DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL: 1s
  DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL: 5s
  DASK_DISTRIBUTED__WORKER__MEMORY__MONITOR_INTERVAL: 1s

services:
  scheduler:
    build: .
    image: jettison:latest
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--no-dashboard"]
    environment: *dask-quiet
    # reachable on the compose network only: a dask client runs any code on the workers, so the
    # scheduler is never published on the host (only the API, behind its token, is)
    expose:
      - "8786"
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('localhost', 8786), 2)"]
      interval: 10s
      timeout: 5s
      retries: 5

  worker:
    image: jettison:latest
    # the preload loads the kernel as the worker starts, before any campaign asks (workers.preload)
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--no-dashboard", "--preload", "workers.preload"]
    environment: *dask-quiet
    depends_on:
      scheduler:
        condition: service_healthy
    volumes:
      - data:/data
    deploy:
      replicas: 2

  api:
    image: jettison:latest
    command: ["jettison", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      JETTISON_SCHEDULER: tcp://scheduler:8786
      JETTISON_DATA_DIR: /data
      JETTISON_API_TOKEN: ${JETTISON_API_TOKEN:?set JETTISON_API_TOKEN}
      JETTISON_MAX_CONCURRENT: "2"
    ports:
      - "8000:8000"
    volumes:
      - data:/data
    depends_on:
      scheduler:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://localhost:8000/healthz', timeout=2)"]
      interval: 10s
      timeout: 5s
      retries: 5

volumes:
  data:
