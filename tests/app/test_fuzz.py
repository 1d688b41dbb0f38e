"""The API against its own OpenAPI document: schemathesis generates requests for every operation
from the document and checks each answer (no 5xx, status codes and bodies as documented, invalid
input refused, ...) against a live server. Queued runs never run: the server has no workers.

One check is left out: ``positive_data_acceptance`` (a schema-valid request must be accepted).
The API has rules across fields that a JSON schema cannot state (the sensorimotor delay at least
the sensing time, exactly one of a sweep's grid, configs or study, the sweep cap); it refuses
those requests with a 422 that names the field, which every other check still reads."""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, given, settings
from live_server import ServerProcess, free_port
from schemathesis.specs.openapi.checks import positive_data_acceptance

EXAMPLES = 15  # per operation


def test_every_operation_answers_as_its_openapi_document_says(tmp_path) -> None:
    server = ServerProcess(
        database_url=f"sqlite:///{tmp_path / 'fuzz.db'}",
        port=free_port(),
        workers=0,
        viewer_port=free_port(),
    )
    server.start()
    try:
        schema = schemathesis.openapi.from_url(f"{server.url}/openapi.json")
        operations = [result.ok() for result in schema.get_all_operations()]
        failures = []
        for operation in operations:

            @settings(
                max_examples=EXAMPLES,
                deadline=None,
                database=None,
                suppress_health_check=list(HealthCheck),
            )
            @given(case=operation.as_strategy())
            def check(case: schemathesis.Case) -> None:
                case.call_and_validate(excluded_checks=[positive_data_acceptance])

            try:
                check()
            except Exception as failure:  # collect every operation's, then fail with all
                failures.append(f"{operation.method.upper()} {operation.path}: {failure}"[:2000])
        assert len(operations) >= 15  # the document lists the API, not just a few routes
        assert not failures, "\n\n".join(failures)
    finally:
        server.stop()
