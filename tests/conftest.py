"""Shared by every test module: ``unity_env`` first, so that mlagents-envs' protobuf modules are
rebuilt for the installed protobuf (unity_env.mlagents_protobuf) whatever a test imports first,
as the console scripts do."""

import unity_env  # noqa: F401

# The longest test files first: the workers take files in this order (pytest-xdist, one file
# per worker at a time), and a long file started last keeps one worker busy after the other
# has finished. Measured on 2 cores (BENCHMARKS.md, the test suite); the rest keep their order.
LONGEST_FIRST = ["test_cli.py", "test_sweep.py", "test_rerun.py", "test_pipeline.py",
                 "test_selection.py", "test_onnx_model.py", "test_resume.py", "test_conditions.py",
                 "test_initialize_from.py", "test_unity.py", "test_multi.py"]  # fmt: skip


def pytest_collection_modifyitems(items):
    def rank(item):
        name = item.path.name
        return LONGEST_FIRST.index(name) if name in LONGEST_FIRST else len(LONGEST_FIRST)

    items.sort(key=rank)  # stable: each file's tests keep their order
