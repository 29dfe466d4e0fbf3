"""Shared by every test module. The suite is a program as the console scripts are: it chooses
the code paths before torch loads (each CPU's fastest, ``train.reproducibility: machine``), and
imports ``unity_env`` first, so that mlagents-envs' protobuf modules are rebuilt for the
installed protobuf (unity_env.wire.api1) whatever a test imports first. The header
names the CPU and its paths, so that a failure report says where it came from."""

from reacher_agent.host import cpu_paths

cpu_paths.choose("machine")

import unity_env  # noqa: E402, F401


def pytest_report_header(config):
    host = cpu_paths.describe("machine")
    repeat = ("any thread count" if host["products_repeat_for_any_thread_count"]
              else "a fixed thread count only")  # fmt: skip
    return (f"cpu: {host['cpu_vendor']} {host['cpu_model']}; torch {host['torch_cpu_capability']}, "
            f"MKL {host['mkl_branch']}: products repeat for {repeat}")  # fmt: skip


# The longest test files first: the workers take files in this order (pytest-xdist, one file
# per worker at a time), and a long file started last keeps one worker busy after the other
# has finished. Measured on 2 cores (docs/benchmarks, the test suite; reordered 2026-12-22 from
# --durations on an AMD EPYC); the rest keep their order.
LONGEST_FIRST = ["test_sweep.py", "test_faults.py", "test_resume.py", "test_rerun.py",
                 "test_selection.py", "test_pipeline.py", "test_cli.py", "test_api4.py",
                 "test_onnx_model.py", "test_conditions.py", "test_unity.py",
                 "test_reproducibility.py", "test_stops.py", "test_initialize_from.py",
                 "test_multi.py", "test_editor.py", "test_eval.py",
                 "test_final_round.py"]  # fmt: skip


def pytest_collection_modifyitems(items):
    def rank(item):
        name = item.path.name
        return LONGEST_FIRST.index(name) if name in LONGEST_FIRST else len(LONGEST_FIRST)

    items.sort(key=rank)  # stable: each file's tests keep their order
