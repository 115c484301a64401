"""The simulated external height reference (what ins.height_reference: external is fed)."""
import numpy as np

from rins_imu_sim.height_reference import HeightReference


def test_height_reference_noise_is_seeded_and_chunk_invariant():
    """The readings' noise: its sigma, the same for any chunking, and its own stream."""
    h = np.zeros(20000)
    one = HeightReference(0.05, 7).measure(h)
    ref = HeightReference(0.05, 7)
    parts = np.concatenate([ref.measure(h[:3]), ref.measure(h[3:1000]), ref.measure(h[1000:])])
    np.testing.assert_array_equal(one, parts)
    assert abs(np.std(one) / 0.05 - 1.0) < 0.03       # 3 sigma of the estimate: 1.5 %
    assert not np.array_equal(one, HeightReference(0.05, 8).measure(h))
    np.testing.assert_array_equal(HeightReference(0.0, 7).measure(h + 2.0), h + 2.0)
