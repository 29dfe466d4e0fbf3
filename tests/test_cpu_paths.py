"""The code paths a process computes with: chosen by the program before torch loads, never by an
import; described as MKL and torch report them; the thread count they allow."""

import json
import os
import subprocess
import sys

import pytest

from reacher_agent.cli import reproducibility_of
from reacher_agent.config import ConfigError, build_config
from reacher_agent.host import cpu_paths
from reacher_agent.host.cpu_paths import MKLBranch
from reacher_agent.host.threads import govern_threads


def fresh(code: str, **env: str) -> dict:
    """Run ``code`` in a new interpreter (with ``env`` added, and MKL_CBWR and
    ATEN_CPU_CAPABILITY as a new shell has them: unset); the JSON it prints last."""
    base = {k: v for k, v in os.environ.items() if k not in ("MKL_CBWR", "ATEN_CPU_CAPABILITY")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**base, **env}, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


def test_importing_the_package_changes_nothing_in_the_process():
    code = """
import json, os, sys
before = dict(os.environ)
import reacher_agent, reacher_agent.host.cpu_paths, reacher_agent.cli.train
import reacher_agent.sweeps.scheduler
light = "torch" not in sys.modules  # the commands' parsers: no torch
import torch
threads, capability = torch.get_num_threads(), torch.backends.cpu.get_cpu_capability()
import reacher_agent.run.wiring, reacher_agent.deploy.policies
import reacher_agent.metrics.rerun_sink
changed = {k for k in set(before) | set(os.environ) if before.get(k) != os.environ.get(k)}
print(json.dumps({"changed": sorted(changed), "light": light,
                  "threads": torch.get_num_threads() == threads,
                  "capability": torch.backends.cpu.get_cpu_capability() == capability}))
"""
    assert fresh(code) == {"changed": [], "light": True, "threads": True, "capability": True}


DESCRIBE = """
import json, sys
from reacher_agent.host import cpu_paths
chose = cpu_paths.choose(sys.argv[1] if len(sys.argv) > 1 else "{choice}")
import torch
print(json.dumps({{**cpu_paths.describe("{choice}"), "chose": chose,
                  "mismatch": cpu_paths.mismatch("{choice}")}}))
"""


def test_every_cpu_computes_on_mkls_compatible_branch_and_torchs_avx2_kernels():
    host = fresh(DESCRIBE.format(choice="every_cpu"), MKL_CBWR="AVX512,STRICT")  # overruled
    assert host["chose"] and host["mismatch"] is None
    assert (host["mkl_branch"], host["torch_cpu_capability"]) == ("COMPATIBLE", "AVX2")
    assert not host["products_repeat_for_any_thread_count"]  # so: one thread


def test_machine_takes_each_cpus_best_branch_in_strict_mode_or_the_users():
    host = fresh(DESCRIBE.format(choice="machine"))
    assert host["chose"] and host["mismatch"] is None and host["mkl_branch"].endswith(",STRICT")
    assert host["reproducibility"] == "machine" and host["cpu_model"]
    kept = fresh(DESCRIBE.format(choice="machine"), MKL_CBWR="COMPATIBLE")
    assert kept["mkl_branch"] == "COMPATIBLE"


def test_a_choice_made_after_torch_loaded_is_refused_and_says_how_to_fix_it():
    code = """
import json
import torch
from reacher_agent.host import cpu_paths
print(json.dumps({"chose": cpu_paths.choose("every_cpu"), "why": cpu_paths.mismatch("every_cpu")}))
"""
    got = fresh(code)
    assert got["chose"] is False
    assert "every_cpu" in got["why"] and "choose('every_cpu') before torch" in got["why"]


@pytest.mark.parametrize(
    ("branch", "repeats"),
    [(MKLBranch("AVX2", True), True), (MKLBranch("AVX512", True), True),
     (MKLBranch("AVX512_E1", True), True), (MKLBranch("AVX2", False), False),
     (MKLBranch("COMPATIBLE", False), False), (MKLBranch("NONE", True), False),
     (MKLBranch("AVX", True), False), (MKLBranch("AVX512_MIC", True), False)],
)  # fmt: skip
def test_products_repeat_for_any_thread_count_only_in_mkls_strict_mode(branch, repeats):
    # MKL's documentation: strict CNR mode for ?gemm on the AVX2 branch and later; an AMD CPU
    # gets no Intel branch (NONE) and so no strict mode
    assert branch.repeats_for_any_thread_count is repeats


def test_the_suite_runs_with_mkl_as_it_reports_itself():
    branch = cpu_paths.mkl_branch()
    assert branch is not None and branch.strict  # AUTO,STRICT, chosen by conftest


@pytest.fixture
def described(monkeypatch):
    """Pretend to run on a CPU whose products do or do not repeat for any thread count."""

    def on(repeat: bool) -> None:
        def describe(choice=None):
            return {"cpu_model": "a CPU", "mkl_branch": "AVX2,STRICT" if repeat else "NONE,STRICT",
                    "torch_cpu_capability": "AVX2", "reproducibility": choice,
                    "products_repeat_for_any_thread_count": repeat}  # fmt: skip

        monkeypatch.setattr(cpu_paths, "describe", describe)
        monkeypatch.setattr(cpu_paths, "mismatch", lambda choice: None)
        monkeypatch.delenv("OMP_NUM_THREADS", raising=False)

    return on


@pytest.mark.parametrize(
    ("repeat", "measured", "choice", "threads", "expect", "says"),
    [(True, None, "machine", 0, "adaptive", "for any thread count and load"),
     (False, True, "machine", 0, "adaptive", "measured at the start"),
     (False, False, "machine", 0, 1, "computes on one thread"),
     (False, False, "machine", 2, 2, "with 2 threads only"),
     (True, None, "every_cpu", 0, 1, "every x86-64 CPU")],
    ids=["intel", "amd-products-repeat", "amd", "amd-fixed", "every-cpu"],
)  # fmt: skip
def test_the_thread_count_adapts_only_where_it_cannot_change_the_curve(
    described, monkeypatch, repeat, measured, choice, threads, expect, says
):
    import torch

    from reacher_agent.host import threads as module

    def probe(config, counts):  # what the run's networks do at each count, here given
        assert measured is not None, "measured only without MKL's strict mode, under machine"
        assert list(counts) == [1, 2]
        return measured

    monkeypatch.setattr(module, "update_repeats", probe)
    monkeypatch.setattr(module, "usable_cpus", lambda: 2.0)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    described(repeat)
    config = build_config({"train": {"reproducibility": choice, "torch_threads": threads}})
    try:
        governor, host = govern_threads(config)
        assert host["torch_threads"] == expect and says in host["message"]
        assert governor.adaptive is (expect == "adaptive")
        assert host["products_repeat_for_any_thread_count"] is (repeat or bool(measured))
    finally:
        torch.set_num_threads(before)


def test_every_cpu_with_more_threads_is_a_config_error_naming_both_keys():
    with pytest.raises(ConfigError) as error:
        build_config({"train": {"reproducibility": "every_cpu", "torch_threads": 2}})
    assert "train.reproducibility" in str(error.value) and "train.torch_threads" in str(error.value)
    with pytest.raises(ConfigError, match="train.reproducibility"):
        build_config({"train": {"reproducibility": "everywhere"}})


def test_a_trained_policy_runs_on_the_paths_of_its_run(tmp_path):
    run = tmp_path / "run"
    (run / "checkpoints" / "episode-000010").mkdir(parents=True)
    (run / "Reacher").mkdir()
    (run / "config.yaml").write_text("train:\n  reproducibility: every_cpu\n")
    for target in (run, run / "checkpoints" / "episode-000010", run / "Reacher.onnx",
                   run / "Reacher" / "Reacher-episode-000010.onnx"):  # fmt: skip
        assert reproducibility_of(target) == "every_cpu"
    assert reproducibility_of(tmp_path / "elsewhere.onnx") == "machine"
    (run / "config.yaml").write_text("train: {}\n")
    assert reproducibility_of(run) == "machine"


def test_the_host_record_tells_cpus_apart_by_family_model_and_stepping(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text(
        "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 25\nmodel\t\t: 1\n"
        "model name\t: AMD EPYC\nstepping\t: 1\nflags\t\t: fpu avx2 fma sse\n\n"
        "processor\t: 1\ncpu family\t: 26\nmodel\t\t: 2\nflags\t\t: avx512f\n"
    )
    assert cpu_paths.cpu_identity(info) == {
        "cpu_family": 25, "cpu_model_number": 1, "cpu_stepping": 1, "cpu_flags": ["avx2", "fma"],
    }  # fmt: skip
    assert cpu_paths.cpu_identity(tmp_path / "none")["cpu_family"] is None
