"""Case 3 at test size (N = 1024, one seed per run): the cooling per collision
d lnT/dc = −(1 − ε²)/2 and Haff's τ with the Enskog frequency (φ <= 0.15), and
Haff's law with the run's own impact statistics and collision rate (φ = 0.3),
within the systematic allowances of validation.config plus 3σ of the
per-interval slopes."""

from validation import haff


def test_haff_case_passes(tmp_path):
    res = haff.run(scale="small", figure_dir=tmp_path, progress=False)
    assert res.failures == [], [c.line() for c in res.failures]
    slopes = [c for c in res.checks if c.quantity.startswith("d lnT/dc")]
    taus = [c for c in res.checks if c.quantity.startswith("Haff τ")]
    # φ = 0.3 (above HAFF_CHAOS_PHI_MAX): the molecular-chaos rows are info and
    # Haff's law with the measured impact statistics and collision rate is judged
    assert len(slopes) == 3 and len(taus) == 3
    assert all(c.measured < 0 for c in slopes)
    dense = [c for c in slopes + taus if "φ=0.3" in c.case]
    assert sum(c.passed is None for c in dense) == 2
    assert all(c.passed for c in dense if c.passed is not None)
    assert (tmp_path / "haff.png").exists()


def test_interval_slope_recovers_an_exact_line():
    import numpy as np

    x = np.linspace(0, 10, 21)
    b, err = haff._interval_slope(x, 3.0 - 0.25 * x)
    assert abs(b + 0.25) < 1e-12 and err < 1e-12
