"""The JSON Schema checker of the C++ server tests (tests/server/server_test_support.cpp):
Debian's python3-jsonschema, Draft 2020-12 as OpenAPI 3.1 has it, with $refs resolved into
proto/openapi.yaml (PyYAML), the same validator as tests/contract/contract_test.py.
Started once per test process; reads one JSON line {"schema": ..., "value": ...} at a time
and answers one JSON line: the list of errors, "message at /json/path", empty when valid.
usage: python3 tests/server/schema_check.py proto/openapi.yaml"""
import json
import sys
import warnings

import jsonschema
import yaml


def main():
    # jsonschema 4.18+ (not Debian 12's 4.10) deprecates RefResolver; the answer is the same.
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    with open(sys.argv[1], encoding="utf-8") as f:
        doc = yaml.safe_load(f)
    for line in sys.stdin:
        request = json.loads(line)
        resolver = jsonschema.RefResolver(base_uri="", referrer=doc)
        validator = jsonschema.Draft202012Validator(request["schema"], resolver=resolver)
        errors = ["%s at $/%s" % (e.message[:200], "/".join(str(p) for p in e.absolute_path))
                  for e in validator.iter_errors(request["value"])]
        sys.stdout.write(json.dumps(errors) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
