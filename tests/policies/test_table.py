"""The policy table: every entry resolves to its factory, and listing them imports none."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from labyrinth_core.errors import PolicyError
from labyrinth_core.policies import POLICIES, ConstantPolicy, RandomPolicy, make_policy, policy_help
from labyrinth_core.sim.physics import PhysicsConfig


@pytest.mark.parametrize("name", sorted(POLICIES))
def test_every_entry_names_a_factory_and_its_syntax(name):
    module, sep, function = POLICIES[name].factory.partition(":")
    assert sep and callable(getattr(importlib.import_module(module), function))
    assert POLICIES[name].help.startswith(name) and POLICIES[name].help in policy_help()


def test_listing_the_policies_imports_no_learner():
    code = (
        "import sys; from labyrinth_core.policies import policy_help; policy_help(); "
        "print('labyrinth_core.learning' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_the_built_in_policies_keep_to_the_boards_tilt_limit():
    limit = PhysicsConfig().max_tilt
    assert isinstance(make_policy("constant:0.02,-0.01"), ConstantPolicy)
    assert make_policy(f"constant:{limit},-{limit}").command == (limit, -limit)
    with pytest.raises(PolicyError, match="out of range"):
        make_policy(f"constant:{limit * 1.01},0")
    policy = make_policy("random")
    assert isinstance(policy, RandomPolicy)
    policy.reset(seed=1)
    commands = [policy.act(None) for _ in range(3000)]  # a long walk reaches the limit and stays within it
    assert max(max(abs(bx), abs(by)) for bx, by in commands) == pytest.approx(limit)
    with pytest.raises(PolicyError, match="no arguments"):
        make_policy("random:3")
