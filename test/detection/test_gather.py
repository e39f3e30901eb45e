"""Blocks gathered before a costly transform."""
import numpy as np

from squeal_ros.detection.gather import BlockGatherer


def test_blocks_come_back_joined_in_order_as_copies():
    g = BlockGatherer(5)
    assert not g and g.take() is None and not g.full
    buf = np.arange(3.0)
    g.add(buf)
    buf[:] = -1.0            # the caller reuses its buffer: the kept copy is unchanged
    assert g and g.n == 3 and not g.full
    g.add(np.array([3.0, 4.0], np.float32))
    assert g.full
    out = g.take()
    np.testing.assert_array_equal(out, [0.0, 1.0, 2.0, 3.0, 4.0])
    assert out.dtype == np.float64 and g.n == 0 and not g and g.take() is None
