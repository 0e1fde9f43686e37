"""Shipped protocols at --scale quick record what they recorded before the compiled kernels, the
snapshot codec and snapshot_every (tests/golden.py says how the digests were made)."""

import json
from pathlib import Path

import pytest
from golden import DIGESTS, digests, made_on

from study.protocol.files import load
from study.running import simulate

PROTOCOLS = Path(__file__).parents[1] / "protocols"
GOLDEN = json.loads(DIGESTS.read_text())


@pytest.mark.skipif(made_on() != GOLDEN["made_on"], reason="the digests were made with another numpy or CPU")
@pytest.mark.parametrize("name", sorted(GOLDEN["protocols"]))
def test_a_shipped_protocol_records_at_quick_scale_what_it_recorded_before(name, tmp_path):
    path = simulate(load(PROTOCOLS / f"{name}.toml"), tmp_path, scale="quick", progress=False)
    assert digests(path) == GOLDEN["protocols"][name]
