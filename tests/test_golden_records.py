"""Shipped protocols at --scale quick record what they recorded before the compiled kernels, the
snapshot codec and snapshot_every (tests/golden.py says how the digests were made)."""

from pathlib import Path

import pytest
from golden import digests, golden

from study.protocol.files import load
from study.running import simulate

PROTOCOLS = Path(__file__).parents[1] / "protocols"
GOLDEN = golden()


@pytest.mark.skipif(GOLDEN is None, reason="no digests were made with this numpy and CPU")
@pytest.mark.parametrize("name", sorted(GOLDEN or {}))
def test_a_shipped_protocol_records_at_quick_scale_what_it_recorded_before(name, tmp_path):
    path = simulate(load(PROTOCOLS / f"{name}.toml"), tmp_path, scale="quick", progress=False)
    assert digests(path) == GOLDEN[name]
