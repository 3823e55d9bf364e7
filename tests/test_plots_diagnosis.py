"""The figures of ``spall diagnose --out`` show the record they were made from (issue 9, bug 1)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

pytest.importorskip("matplotlib")


@lru_cache(maxsize=4)
def _diagnosis(width_m, seed, resonance_hz):
    from diagnostics import diagnose
    from simulator import simulate_record

    rec = simulate_record(width_m, snr_db=10, seed=seed, resonance_hz=resonance_hz)
    return diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing=rec.bearing), rec


def _image(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())


def test_kurtogram_figure_shows_the_records_kurtogram():
    # Two records whose kurtograms differ (out-of-band vs in-band resonance): the figures must
    # differ too. The field was read under a wrong name, so every figure was the same placeholder.
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from spall.plots.diagnosis import kurtogram_figure

    images = []
    for width_m, seed, res in ((2e-3, 1, 15000.0), (3.5e-3, 2, 3500.0)):
        diag, _ = _diagnosis(width_m, seed, res)
        kg = diag.stages.band.kurtogram
        fig = kurtogram_figure(diag)
        FigureCanvasAgg(fig)
        ax = fig.axes[0]
        assert ax.images, "the kurtogram figure has no image (placeholder drawn)"
        np.testing.assert_array_equal(ax.images[0].get_array(), kg.kurtosis_map)
        images.append(_image(fig))
    assert images[0].shape == images[1].shape
    assert np.any(images[0] != images[1])


def test_envelope_figure_shows_the_spectrum_fault_identification_analysed():
    from spall.plots.diagnosis import envelope_figure

    diag, rec = _diagnosis(2e-3, 1, 15000.0)
    fault = diag.stages.fault
    line = envelope_figure(diag, rec.signal).axes[0].lines[0]
    n = line.get_xdata().size
    assert n > 10
    np.testing.assert_array_equal(line.get_xdata(), fault.ses_frequencies_hz[:n])
    np.testing.assert_array_equal(line.get_ydata(), fault.ses[:n])
    assert not fault.ses.flags.writeable
