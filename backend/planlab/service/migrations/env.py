"""Alembic environment: run by :func:`planlab.service.store.migrate` (or the alembic CLI
with ``-x url=...``) on the connection it is given."""

from alembic import context
from sqlalchemy import create_engine

from planlab.service.models import Base

config = context.config
connection = config.attributes.get("connection")


def run(connection) -> None:
    context.configure(connection=connection, target_metadata=Base.metadata, render_as_batch=True)
    with context.begin_transaction():
        context.run_migrations()


if connection is not None:
    run(connection)
else:
    url = context.get_x_argument(as_dictionary=True).get("url") or config.get_main_option("sqlalchemy.url")
    with create_engine(url).connect() as own_connection:
        run(own_connection)
