"""The thread governor: a fixed count is obeyed, an adaptive one follows the free cores, and the
load of other processes is measured for real."""

import os
import subprocess
import sys
import time

import pytest
import torch

from reacher_agent.host import cpu_paths, threads
from reacher_agent.host.cpus import usable_cpus
from reacher_agent.host.threads import ThreadGovernor, busy_seconds


@pytest.fixture(autouse=True)
def restore_threads():
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


def test_usable_cpus_are_the_affinity_set_at_most():
    assert 1 <= usable_cpus() <= len(os.sched_getaffinity(0))


def test_the_suite_computes_on_each_cpus_fastest_paths():
    # chosen by conftest before torch loaded, as reacher-train chooses them
    assert os.environ["MKL_CBWR"] == "AUTO,STRICT"
    host = cpu_paths.describe()
    assert host["mkl_branch"].endswith(",STRICT")
    assert host["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()


def test_products_repeat_as_the_cpu_promises():
    """Where MKL's strict mode holds (Intel, AVX2 and later), a product is the same bits for any
    thread count and, row by row, any batch size; elsewhere (AMD) it repeats at a fixed count,
    and the learner computes on one thread (test_train_threads)."""
    generator = torch.Generator().manual_seed(0)
    x = torch.randn(128, 37, generator=generator)
    w1, w2 = torch.randn(37, 400, generator=generator), torch.randn(400, 300, generator=generator)

    def product(rows: int = 128) -> torch.Tensor:
        return torch.relu(x[:rows] @ w1) @ w2

    assert torch.equal(product(), product())  # the same count, the same bits: on every CPU
    if not cpu_paths.describe()["products_repeat_for_any_thread_count"]:
        return
    results = []
    for count in (1, 2):
        torch.set_num_threads(count)
        results.append(product())
        for rows in (1, 4, 15):  # a few arms acting: a row's bits do not depend on the rest
            assert torch.equal(product(rows), results[-1][:rows])
    assert torch.equal(results[0], results[1])


def test_a_requested_count_is_fixed(monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    governor = ThreadGovernor(requested=3)
    assert not governor.adaptive and governor.threads == 3
    governor.tick()
    assert governor.threads == 3
    # the updates compute on it; everything else (acting: a few rows) on one thread
    assert torch.get_num_threads() == 1
    with governor.updating():
        assert torch.get_num_threads() == 3
    assert torch.get_num_threads() == 1


def test_omp_num_threads_fixes_it_too(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    torch.set_num_threads(1)  # what torch made of it at start
    governor = ThreadGovernor(requested=0)
    assert not governor.adaptive and governor.threads == 1


class ScriptedLoad(ThreadGovernor):
    """Test double: the other processes' load comes from a list instead of /proc."""

    def __init__(self, loads, cpus):
        super().__init__(requested=0)
        self.adaptive, self.cpus, self.loads = True, cpus, list(loads)
        self.most = self.threads = int(cpus)

    def others(self):
        return self.loads.pop(0)


def test_adaptive_count_follows_the_free_cores_after_two_agreeing_measurements(monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    governor = ScriptedLoad([1.0, 0.2, 1.0, 1.0, 1.1, 0.0, 0.0, 3.5, 3.5], cpus=4)
    seen = []
    for _ in range(9):
        governor.tick()
        with governor.updating():
            seen.append(torch.get_num_threads())
    # one busy core: 3 threads, but only once two measurements agree; an idle machine: all 4;
    # more load than cores: still one
    assert seen == [4, 4, 4, 3, 3, 3, 4, 4, 1]


def test_others_measures_a_busy_neighbour():
    if busy_seconds(os.sched_getaffinity(0)) is None:
        pytest.skip("no /proc/stat")
    governor = ThreadGovernor(requested=1, interval=0.2)
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.5)  # let it start
        governor.others()  # a fresh window
        time.sleep(1.0)
        load = governor.others()
    finally:
        hog.kill()
        hog.wait()
    assert load is not None and 0.6 <= load <= usable_cpus() + 0.1


def test_others_waits_for_a_full_interval():
    governor = ThreadGovernor(requested=1, interval=10.0)
    assert governor.others() is None


def test_no_proc_stat_leaves_torch_alone(monkeypatch, tmp_path):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setattr(threads, "PROC_STAT", tmp_path / "missing")
    torch.set_num_threads(2)
    governor = ThreadGovernor(requested=0)
    assert not governor.adaptive and governor.threads == 2  # torch's default, for the updates


def test_the_networks_are_measured_at_each_thread_count(monkeypatch):
    from reacher_agent.config import build_config

    config = build_config({"ddpg": {"actor_hidden": [16, 8], "critic_hidden": [16, 8]}})
    torch.manual_seed(5)
    state = torch.random.get_rng_state()
    torch.set_num_threads(3)
    assert threads.update_repeats(config, range(2, 3))  # one count: nothing to differ from
    assert torch.equal(torch.random.get_rng_state(), state)  # the process's generator untouched
    assert torch.get_num_threads() == 3  # and its thread count left as it was
    # (a real difference: on an AMD EPYC, MKL splits this network's 16x8 weight gradients
    # across 2 threads, changing their bits, and none of [128, 128]'s or [400, 300]'s: the
    # curves themselves are compared in test_reproducibility)
    seen = []
    real = torch.nn.functional.linear

    def linear(x, weight, bias=None):  # a product whose bits change with the thread count
        seen.append((x.shape[0], torch.get_num_threads()))
        return real(x, weight, bias) + 1e-6 * torch.get_num_threads()

    monkeypatch.setattr(torch.nn.functional, "linear", linear)
    assert not threads.update_repeats(config, range(1, 3))
    # each count: the actor, then the critic on its actions, on the batch, three layers each
    assert seen == [(256, count) for count in (1, 2) for _ in range(6)]
