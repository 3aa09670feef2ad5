#!/usr/bin/env python3
"""The JSON Schema of docs/batch.md (the ```json schema block) against the example manifests
of docs/examples/ (must validate) and known-bad manifests (must not): python3-jsonschema.
Run by CTest (batch_schema_examples)."""
import glob
import json
import os
import sys

import jsonschema

root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..")
text = open(os.path.join(root, "docs", "batch.md")).read()
start = text.index("```json schema\n") + len("```json schema\n")
schema = json.loads(text[start:text.index("```", start)])
jsonschema.Draft7Validator.check_schema(schema)
validator = jsonschema.Draft7Validator(schema)

examples = sorted(glob.glob(os.path.join(root, "docs", "examples", "*.json")))
assert examples, "no example manifest in docs/examples"
failures = 0
for path in examples:
    errors = list(validator.iter_errors(json.load(open(path))))
    for e in errors:
        print(f"{path}: {e.message} at {list(e.path)}")
    failures += len(errors)

# The example block of docs/batch.md itself (the first ```json block).
first = text.index("```json\n") + len("```json\n")
doc_example = json.loads(text[first:text.index("```", first)])
for e in validator.iter_errors(doc_example):
    print(f"docs/batch.md example: {e.message}")
    failures += 1

bad = [
    {},                                                         # no version
    {"retex_batch": 2, "jobs": [{"name": "a", "command": "synth"}]},
    {"retex_batch": 1},                                         # no jobs
    {"retex_batch": 1, "jobs": []},
    {"retex_batch": 1, "jobs": [{"name": "a/b", "command": "synth"}]},
    {"retex_batch": 1, "jobs": [{"name": "a", "command": "synth", "extra": 1}]},
    {"retex_batch": 1, "jobs": [{"name": "a", "command": "synth", "options": {"size": 1}}]},
    {"retex_batch": 1, "jobs": [{"name": "a", "command": "synth", "options": {"--size": None}}]},
    {"retex_batch": 1, "jobs": [{"name": "a", "command": "synth", "options": {"--s": []}}]},
    {"retex_batch": 1, "generate": [{"name": "g", "command": "synth"}]},
    {"retex_batch": 1, "generate": [{"name": "g", "command": "synth", "for_each": {"x": {"glob": "a", "values": [1]}}}]},
    {"retex_batch": 1, "generate": [{"name": "g", "command": "synth", "for_each": {"1x": [1]}}]},
]
for m in bad:
    if validator.is_valid(m):
        print(f"a bad manifest validates: {json.dumps(m)}")
        failures += 1
print(f"{len(examples)} example(s), {len(bad)} bad manifests, {failures} failure(s)")
sys.exit(1 if failures else 0)
