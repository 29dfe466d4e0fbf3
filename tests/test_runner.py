"""The studies' runner (benchmarks/runner.py): what a setting's name stands for."""

import pytest

from benchmarks.runner import setting_values


def test_a_setting_name_sets_its_values_and_says_tau_and_the_early_schedule_always():
    assert setting_values("8x1-b256-h128x128-n3-t0.02-e2") == [
        "ddpg.update_every=8", "ddpg.gradient_steps=1", "ddpg.batch_size=256",
        "ddpg.actor_hidden=[128,128]", "ddpg.critic_hidden=[128,128]", "ddpg.n_step=3",
        "ddpg.tau=0.02", "ddpg.early_update_every=2",
    ]  # fmt: skip
    # without -t and -e: what the studies before them ran with, whatever today's default is
    assert setting_values("4x1")[-2:] == ["ddpg.tau=0.005", "ddpg.early_update_every=null"]


def test_a_name_outside_the_grammar_says_the_grammar():
    grammar = r"EVERYxSTEPS\[-bBATCH\]\[-hSIZES\]\[-nN\]\[-tTAU\]\[-eE\], not '4x'"
    with pytest.raises(SystemExit, match=grammar):
        setting_values("4x")
