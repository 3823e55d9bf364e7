"""``spall simulate`` — write a simulated faulty-bearing record and its labels.

A thin wrapper over :func:`simulator.simulate_record` and :func:`simulator.write_record`.
Bad values (negative width, width not smaller than the ball, a rate that cannot be reached, unknown
bearing, unwritable path) give one line on stderr and exit code 2; they are all checked before the
simulation runs, and nothing is written.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from spall_core.errors import ParameterError

__all__ = ["add_parser", "run"]

DESCRIPTION = """\
Simulate one record of the faulty 6307 rig bearing (5-DOF model of Cui et al. 2016) through the
rig's acquisition chain, and write it with a JSON sidecar of labels (entry/exit time of every ball
passage, BPFO, cage speed, defect angle, T_AB, all model parameters).

The model is integrated at OVERSAMPLE x FS (default 32 x 15,360 Hz = 491.52 kHz), then low-passed
(zero-phase, delay-compensated FIR) and decimated to FS. Note: the paper's 15 kHz resonator lies
above the 7,680 Hz Nyquist of the rig rate, so the record shows the band-limited outer-race
acceleration, not the resonator ringing; use --resonance-hz 3500 to put the resonance in band.
Each ball's contact is Hertz (Eq. 8) with its onset spread over the lubricant's EHL film, so a
healthy bearing's load-zone entries are smooth; --dry-contact keeps the paper's dry law.
"""

EXAMPLES = """\
examples:
  spall simulate --width-mm 2 --out rig_2mm.csv
      the paper's rig: 2 mm spall, 1500 rpm, 15,360 Hz, 8192 samples, no noise
  spall simulate --width-mm 3.5 --snr-db 0 --slip 0.01 --seed 7 --out noisy.npz
      0 dB white noise and 1 % cage slip, reproducible from seed 7
  spall simulate --width-mm 2 --resonance-hz 3500 --out inband.wav --plot
      resonance inside the band (ringing bursts), float32 WAV and a PNG figure
  spall simulate --width-mm 0.5 --fs 983040 --samples 200000 --oversample 1 --out raw.npz
      the raw model output at 983 kHz (no anti-alias filter); 0.2 s = 15 fault periods at
      1500 rpm, so that `spall diagnose raw.npz` can tell the fault (it needs at least 3)
  spall simulate --realistic --bearing 6205 --width-mm 2 --rpm 1200 --fs 51200 --samples 51200 \
      --oversample 8 --modes 3 --speed-fluctuation 0.005 --snr-db 0 --seed 3 --out real.npz
      realistic path: finite ball with mass in the spall (struck by the trailing edge), 3 random in-band
      modes and a sensor resonance, 0.5 %% RMS slow speed fluctuation; the sidecar adds
      contact_loss_s, impact_s, reload_s, transfer_path, ... (see simulator.realistic)
  spall simulate --realistic --ball-path rectangle --no-transfer-path --width-mm 2 --out rect.csv
      the paper's rectangular defect through the realistic kernel (contact-change labels only)

output: FILE (.csv with header time_s,acceleration_m_s2 | .wav float32 | .npz) and FILE's stem
.json; with --plot also the stem .png. Existing files are kept unless --force.
exit codes: 0 written, 2 bad arguments (nothing written)
"""


def add_parser(subparsers, *, name: str, help: str) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help,
        description=DESCRIPTION,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--width-mm",
        type=float,
        required=True,
        metavar="L",
        help="defect width along the rolling direction, mm (0 = healthy; < ball diameter)",
    )
    p.add_argument("--rpm", type=float, default=1500.0, help="shaft speed, rpm (default 1500)")
    p.add_argument("--fs", type=float, default=15360.0, metavar="HZ", help="output rate, Hz (default 15360)")
    p.add_argument("--samples", type=int, default=8192, metavar="N", help="output length (default 8192)")
    p.add_argument(
        "--snr-db",
        type=float,
        default=None,
        metavar="DB",
        help="add white Gaussian noise at this SNR, 10·log10(mean(x²)/σ²) (default: no noise)",
    )
    p.add_argument(
        "--slip",
        type=float,
        default=0.0,
        help="cage slip, coefficient of variation of the ball-pass interval (0.01 = 1 %%)",
    )
    p.add_argument(
        "--resonance-hz",
        type=float,
        default=15000.0,
        metavar="HZ",
        help="resonator frequency, Hz (default 15000, the paper's)",
    )
    p.add_argument("--load-n", type=float, default=1000.0, metavar="N", help="radial load, N (default 1000)")
    p.add_argument("--depth-um", type=float, default=50.0, metavar="UM", help="defect depth, µm (default 50)")
    p.add_argument(
        "--bearing",
        default="6307",
        help="catalogue bearing (6307, 6205, mfpt) or a geometry .json file (default 6307)",
    )
    p.add_argument(
        "--oversample",
        type=int,
        default=32,
        metavar="K",
        help="internal rate = K × --fs, must reach 100 kHz (default 32; 1 = raw model output)",
    )
    p.add_argument(
        "--dry-contact",
        action="store_true",
        help="the paper's dry Hertz law (Eq. 8) at every ball's onset, instead of Hertz with the EHL "
        "film's smooth onset (default; same A-B timing, but the dry onset makes each load-zone entry "
        "of a healthy bearing an impulsive BPFO event)",
    )
    g = p.add_argument_group("realistic path (issue 11; off by default: the paper's model)")
    g.add_argument(
        "--realistic",
        action="store_true",
        help="finite ball in the spall, structural transfer path, speed fluctuation, event labels",
    )
    g.add_argument(
        "--ball-path",
        choices=("finite", "rectangle"),
        default=None,
        help="depth seen by the ball: finite (ball radius and edges, default) or the paper's rectangle",
    )
    g.add_argument(
        "--massless-ball",
        action="store_true",
        help="leave out the ball's radial inertia in the spall (smooth re-load instead of an exit impact)",
    )
    g.add_argument(
        "--modes",
        type=int,
        default=None,
        metavar="N",
        help="in-band structural modes of the random transfer path, 0-20 (default 3; 0 = sensor only)",
    )
    g.add_argument(
        "--no-transfer-path",
        action="store_true",
        help="measure the 5-DOF resonator yb'' as the paper does, not the sensor behind the structure",
    )
    g.add_argument(
        "--speed-fluctuation",
        type=float,
        default=None,
        metavar="F",
        help="RMS relative slow speed fluctuation, 0-0.1 (0.005 = 0.5 %%; default 0)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed for slip and noise (default 0)")
    p.add_argument("--out", required=True, metavar="FILE", help="output file: .csv, .wav or .npz")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.add_argument("--plot", action="store_true", help="also write <stem>.png: the record and one passage")
    p.set_defaults(user_error_exit=2)
    return p


def _finite(name: str, value: float, *, positive: bool = False, non_negative: bool = False) -> float:
    if not math.isfinite(value):
        raise ParameterError(f"{name} {value!r} must be a finite number")
    if positive and value <= 0:
        raise ParameterError(f"{name} {value:g} must be > 0")
    if non_negative and value < 0:
        raise ParameterError(f"{name} {value:g} must be >= 0")
    return value


def _realism(args):
    """The :class:`simulator.realistic.Realism` of the flags (None without --realistic)."""
    given = [
        flag
        for flag, value in (
            ("--ball-path", args.ball_path),
            ("--modes", args.modes),
            ("--speed-fluctuation", args.speed_fluctuation),
            ("--no-transfer-path", args.no_transfer_path or None),
            ("--massless-ball", args.massless_ball or None),
        )
        if value is not None
    ]
    if not args.realistic:
        if given:
            raise ParameterError(f"{', '.join(given)} only apply to the realistic path; add --realistic")
        return None
    if args.modes is not None and args.no_transfer_path:
        raise ParameterError("--modes and --no-transfer-path contradict each other; give one")
    if args.modes is not None and not 0 <= args.modes <= 20:
        raise ParameterError(f"--modes {args.modes} must be in 0..20")
    fluct = 0.0 if args.speed_fluctuation is None else _finite("--speed-fluctuation", args.speed_fluctuation)
    if not 0.0 <= fluct <= 0.1:
        raise ParameterError(f"--speed-fluctuation {fluct:g} must be in [0, 0.1] (0.005 = 0.5 % RMS)")
    if not args.no_transfer_path and args.fs * 0.45 <= 2000.0 and (args.modes or 3) > 0:
        raise ParameterError(
            f"--fs {args.fs:g}: no room for in-band modes above 2 kHz; raise --fs or use --modes 0"
        )
    from simulator.realistic import Realism

    return Realism(
        ball_path=args.ball_path != "rectangle",
        ball_inertia=args.ball_path != "rectangle" and not args.massless_ball,
        n_modes=None if args.no_transfer_path else (3 if args.modes is None else args.modes),
        speed_fluctuation=fluct,
    )


def run(args) -> int:
    from spall_core.bearing import get_bearing
    from spall_io.records import check_record_path

    # cheap checks first, with the flag names the user typed
    geometry = get_bearing(args.bearing)
    width_mm = _finite("--width-mm", args.width_mm, non_negative=True)
    if width_mm >= geometry.ball_diameter_m * 1e3:
        raise ParameterError(
            f"--width-mm {width_mm:g} must be smaller than the ball diameter "
            f"{geometry.ball_diameter_m * 1e3:g} mm of bearing {geometry.name}"
        )
    _finite("--rpm", args.rpm, positive=True)
    _finite("--fs", args.fs, positive=True)
    _finite("--depth-um", args.depth_um, non_negative=True)
    _finite("--load-n", args.load_n, positive=True)
    _finite("--resonance-hz", args.resonance_hz, positive=True)
    if args.oversample < 1:
        raise ParameterError(f"--oversample {args.oversample} must be an integer >= 1")
    if args.fs * args.oversample < 100_000.0:
        need = math.ceil(100_000.0 / args.fs)
        raise ParameterError(
            f"rate cannot be reached: --oversample {args.oversample} × --fs {args.fs:g} = "
            f"{args.oversample * args.fs:g} Hz is below the model's minimum internal rate of 100 kHz; "
            f"use --oversample {need} or more"
        )
    if args.fs * args.oversample > 20e6:
        raise ParameterError(
            f"rate cannot be reached: --oversample {args.oversample} × --fs {args.fs:g} = "
            f"{args.oversample * args.fs:g} Hz is above the 20 MHz the simulator integrates in reasonable "
            "time; lower --oversample (1 = raw model output at --fs)"
        )
    realism = _realism(args)
    out = Path(args.out)
    data_path, side_path, _ = check_record_path(out, force=args.force)
    png = out.with_suffix(".png")
    if args.plot:
        from spall_io.fileio import check_writable

        check_writable(png, force=args.force)

    from simulator import simulate_record
    from spall_io.records import write_record

    rec = simulate_record(
        width_mm / 1e3,
        shaft_speed_hz=args.rpm / 60.0,
        bearing=geometry,
        fs=args.fs,
        n_samples=args.samples,
        oversample=args.oversample,
        snr_db=args.snr_db,
        slip=args.slip,
        resonance_hz=args.resonance_hz,
        load_n=args.load_n,
        depth_m=args.depth_um / 1e6,
        seed=args.seed,
        realism=realism,
        film_m=0.0 if args.dry_contact else None,
    )
    png_bytes = None
    if args.plot:  # render before writing anything, so a plotting failure leaves no partial output
        import io

        from spall.plots.record import plot_record

        buf = io.BytesIO()
        plot_record(rec).savefig(buf, format="png", dpi=110)
        png_bytes = buf.getvalue()
    data_path, side_path = write_record(rec, out, force=args.force)
    written = [str(data_path), str(side_path)]
    if png_bytes is not None:
        from spall_io.fileio import atomic_path

        with atomic_path(png) as tmp:
            tmp.write_bytes(png_bytes)
        written.append(str(png))
    noise = "no noise" if rec.snr_db is None else f"SNR {rec.snr_db:g} dB"
    print(
        f"wrote {', '.join(written)}: {rec.n_samples} samples at {rec.fs_hz:g} Hz ({rec.duration_s:.3f} s), "
        f"L = {rec.width_m * 1e3:g} mm, T_AB = {rec.t_ab_s * 1e6:.2f} µs, BPFO = {rec.bpfo_hz:.3f} Hz, "
        f"{rec.n_passages} passages, {noise}"
    )
    return 0
