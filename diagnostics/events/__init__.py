"""Ball entry (A) and exit (B) events of an outer-race spall, with sub-sample timing.

Physics (Cui et al., JSV 364 (2016) 67–76, §3 and Figs. 4–6; Sawalhi & Randall, MSSP 22 (2008)
1924–1951): when a ball rolls into the spall it unloads and the outer-race acceleration steps **down**
(A); when it rolls out it re-loads and the acceleration steps **up** (B), 2.5–3 times larger. Each step
excites the shaft–contact mode (1.2–1.9 kHz at the paper's rig), the pedestal mode (~160 Hz) and, on a
real machine, structural resonances. Cui's point C (the first maximum after A) is not an event and is
never used; no threshold decides a time.

Method
------
1. **Timing signal.** A step is the only part of the record whose spectrum reaches the top of the band
   with a ``1/f`` slope; the ringing it excites is narrow-band and lower. The record is therefore
   filtered, zero-phase in the FFT domain, by ``H(f) = HP(f)·LP(f)``: a raised-cosine high-pass that
   removes the modes (default 0.24–0.29·fs, 3.7–4.5 kHz at 15,360 Hz) and a raised-cosine low-pass
   (0.38–0.45·fs) that stands for the acquisition's anti-alias filter (any converter flat to 0.38·fs
   gives the same result). A step of height J at time t0 then becomes the pulse ``J·p(t − t0)`` with
   ``p`` known exactly (:class:`StepPulse`): odd about t0, so the fit is free of filter delay.
2. **Passages.** The timing signal's energy is folded at the measured fault period; each passage's
   exit pulse is located near its predicted time (tolerating slip), and passages are aligned to
   sub-sample precision by cross-correlating the band-passed record, envelope first, then waveform,
   with the running average. Slip moves a passage as a whole and leaves its A→B interval exact, so the
   average keeps sharp pulses while noise drops by √N.
3. **Template fit.** On the averaged passage, B is the strongest pulse. A is anchored at the broadband
   onset of the passage (a variance change point, then the earliest downward step of comparable height
   that explains most of the local variance) and fitted in the timing signal within ±1.5 samples of it;
   both onsets are then fitted jointly by variable projection (Gauss–Newton; ``y(n) = a·p(n − tA) +
   b·p(n − tB)``, amplitudes linear, onsets continuous). When T_AB is long enough a second pass in a
   narrower band further above the modes refines them (the trap at L ≈ 1 mm).
4. **Per passage and interval.** Each passage's A and B follow from the linear influence of its
   samples on the template fit (the delta method); T_AB's sampling distribution comes from templates
   re-averaged from passages drawn with replacement and re-fitted. Evidence of each step is measured
   along the pulse from the passages' scatter (the noise is band-limited like the pulse).
5. **In-band resonance.** A lightly damped resonance near the timing band (a real housing, or the
   simulator's ``--resonance-hz 3500``) turns each step into a ringing burst. A candidate is a narrow
   peak of the record's (or, under noise, the averaged passage's) spectrum; its pole pair is refined by
   AR(2) on the ringing after B and inverted by the two-pole prediction-error filter — the blind inverse
   filtering of Endo & Randall (MSSP 21 (2007) 906–919) reduced to the one mode that matters; causal
   with unit lead tap, it delays A and B alike. Both readings, inverted and not, are fitted; the one the
   two-pulse model explains better is kept and the other is reported with it.

Package
-------
Each step is a module of small pure functions returning a small frozen result:

``settings``       :class:`EventSettings` (every field validated at construction)
``timing``         step 1, the timing signal and :class:`StepPulse`
``passages``       step 2, fold, align and average the passages (:class:`~.passages.Passages`)
``resonance``      step 3, an in-band resonance: found, measured, inverted
``fit``            step 4, the two-event fit on the averaged passage (:class:`~.fit.TwoEventFit`)
``influence``      step 5, per-passage A and B and the evidence of each step
``bootstrap``      step 6, outliers dropped, T_AB's sampling distribution
``step_template``  the estimator that runs steps 1–6 on one reading of the record
``locate``         :func:`locate_events`: the readings (resonance inverted or not) and the choice
``analysis``       :class:`EventAnalysis`, what the stage returns
"""

from diagnostics.events.analysis import EventAnalysis
from diagnostics.events.influence import reject_outliers
from diagnostics.events.locate import locate_events
from diagnostics.events.passages import find_passages
from diagnostics.events.resonance import invert_resonance
from diagnostics.events.settings import EventSettings
from diagnostics.events.timing import StepPulse, step_pulse, timing_filter_response, timing_signal

__all__ = [
    "EventAnalysis",
    "EventSettings",
    "StepPulse",
    "find_passages",
    "invert_resonance",
    "locate_events",
    "reject_outliers",
    "step_pulse",
    "timing_filter_response",
    "timing_signal",
]
