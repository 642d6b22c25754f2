# planlab scaled out: the API in front of a Dask cluster, PostgreSQL for the store.
#   docker compose up --scale worker=8
# The API listens on 127.0.0.1:8000 of the host only; put a proxy in front to publish it.
services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: planlab
      POSTGRES_PASSWORD: planlab
      POSTGRES_DB: planlab
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U planlab"]
      interval: 5s
      retries: 10

  scheduler:
    build: .
    image: planlab:latest
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--dashboard-address", ":8787"]

  worker:
    image: planlab:latest
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--memory-limit", "2GiB"]
    environment:
      PLANLAB_DATA_DIR: /data
    volumes:
      - data:/data
    depends_on:
      - scheduler

  api:
    image: planlab:latest
    command: ["planlab", "api", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      DATABASE_URL: postgresql+psycopg://planlab:planlab@postgres:5432/planlab
      PLANLAB_EXECUTOR: dask://scheduler:8786
      PLANLAB_DATA_DIR: /data
      PLANLAB_API_TOKEN: ${PLANLAB_API_TOKEN:-}
    volumes:
      - data:/data
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      postgres:
        condition: service_healthy
      scheduler:
        condition: service_started

  workbench:
    image: planlab:latest
    command: ["python", "-m", "planlab_workbench", "--api", "http://api:8000", "--host", "0.0.0.0", "--port", "8080"]
    ports:
      - "127.0.0.1:8080:8080"
    depends_on:
      - api

volumes:
  pgdata:
  data:
