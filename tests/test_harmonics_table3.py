"""Table 3 of `000_458aeb0ddcb5d5c1.txt` in the `dft` spectral scaling (issue 13 item 6).

The paper's Table 3 is labelled "microstrain p-p", but its values are a quarter of flapjax's
peak-to-peak $2|c_n|$: they match $|X_n|/N$ of a two-sided DFT, which for
$x_j = |c_n|\\cos(2\\pi n j/N + \\varphi)$ is $|c_n|/2$ (`flapjax.signal` module docstring).
The test solves the preset wings as they are (no model parameter changed) and asks the
registered output for that scaling.
"""

import numpy as np
import pytest

import flapjax as fj
from flapjax.config.published import SCHWAB2019_PAPER
from flapjax.outputs import OUTPUTS


@pytest.mark.slow  # two steady solves (~10 s)
def test_table3_in_dft_scaling(air1, air2):
    for coupling, model in (("one-way", air1), ("two-way", air2)):
        sol = fj.steady_state(model)
        dft = float(OUTPUTS["harmonic"](sol, sensor="gauge", order=1, scaling="dft"))
        pp = float(OUTPUTS["harmonic"](sol, sensor="gauge", order=1))
        amp = float(OUTPUTS["harmonic"](sol, sensor="gauge", order=1, scaling="amplitude"))
        # Table 3, theory rows: 351 (one-way) and 350 (two-way) at 1w; within 3 %
        paper = SCHWAB2019_PAPER[coupling][1]
        assert abs(dft / paper - 1) < 0.03, (coupling, dft, paper)
        # the scalings of one solve: pp = 2 amplitude = 4 dft
        np.testing.assert_allclose([pp, amp], [4 * dft, 2 * dft], rtol=1e-12)
        # and the same from the strain series itself: |X_1|/N of numpy's two-sided FFT of
        # one period on the solver's grid
        x = np.asarray(sol.output("gauge"))
        np.testing.assert_allclose(np.abs(np.fft.fft(x)[1]) / x.size, dft, rtol=1e-6)
        # the harmonics output (sweeps) in the same scaling
        both = np.asarray(OUTPUTS["harmonics"](sol, orders=(1, 3), scaling="dft"))
        np.testing.assert_allclose(both[0, 0], dft, rtol=1e-12)
