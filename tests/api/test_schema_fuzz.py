"""Property-based fuzzing of the live API from its own OpenAPI schema (schemathesis).

Every generated request must get a documented status, never a 5xx, with a body that
matches the schema of that status.  Bounded: a couple of dozen examples per operation.
(Driven through hypothesis directly: schemathesis' pytest plugin does not run on pytest 9.)
"""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis import checks

from apitools import small_env

CHECKS = [checks.not_a_server_error, checks.status_code_conformance, checks.content_type_conformance,
          checks.response_schema_conformance]
EXAMPLES = 15


def test_every_operation_conforms_to_the_schema(make_server):
    # A server of its own: benchmarks and jobs the fuzzer manages to submit stay off the shared pool.
    server = make_server(PLANLAB_WORKERS="1", PLANLAB_MAX_QUEUED_JOBS="3").start()
    with server.client() as client:
        client.upload_environment(small_env())
    schema = schemathesis.openapi.from_url(f"{server.url}/openapi.json")
    operations = [result.ok() for result in schema.get_all_operations()]
    assert len(operations) >= 15
    for operation in operations:
        @given(case=operation.as_strategy())
        @settings(max_examples=EXAMPLES, deadline=None, database=None, suppress_health_check=list(HealthCheck))
        def exercise(case):
            case.call_and_validate(checks=CHECKS, timeout=60)

        exercise()
