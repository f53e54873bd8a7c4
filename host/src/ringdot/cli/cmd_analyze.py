"""``ringdot analyze rupsook-design|upsook-outage|ufsook-ber``: the design and error math of §2, §3,
§5."""

from __future__ import annotations

import argparse

from ringdot.cli.main import print_json
from ringdot.cli.outputs import writes


def register(reg) -> None:
    p = reg.subcommand(
        "analyze", "rupsook-design", "RUPSOOK robust c/SPB range and timing (eq. 5.2-5.23)", _rup
    )
    p.add_argument("--fps", type=float, required=True, help="nominal camera frame rate")
    p.add_argument("--bits", type=int, required=True, help="ID bits B")
    p.add_argument("--header", choices=("long", "short"), default="long")
    p.add_argument("--exposure", type=float, default=100e-6, help="exposure time S (s)")
    p.add_argument("--low", type=float, default=40.0, help="low amplitude A_L")
    p.add_argument("--high", type=float, default=160.0, help="high amplitude A_H")
    p.add_argument("--threshold-error", type=float, default=0.0, help="threshold error dQ = Q - Q0")
    p.add_argument("--noise-max", type=float, default=0.0, help="maximum noise amplitude A_n")
    p.add_argument("--jitter", type=float, default=0.0, help="maximum jitter tau_j (s)")
    p.add_argument("--spb", type=float, default=None, help="use this SPB instead of c_opt")
    p.add_argument(
        "--cam-freq-error",
        type=float,
        default=None,
        help="camera frequency error (Hz, real - nominal)",
    )
    p.add_argument("--json", action="store_true")

    u = reg.subcommand(
        "analyze", "upsook-outage", "UPSOOK outage period and length (eq. 3.8-3.18)", _ups
    )
    u.add_argument("--fps", type=float, required=True)
    u.add_argument("--n", type=int, required=True, help="carrier multiple n")
    u.add_argument("--slip", type=float, required=True, help="slip delta = T~_CAM - n T_data (s)")
    u.add_argument("--exposure", type=float, required=True, help="exposure time S (s)")
    u.add_argument("--low", type=float, required=True)
    u.add_argument("--high", type=float, required=True)
    u.add_argument("--threshold", type=float, required=True, help="decision threshold Q")
    u.add_argument("--noise-max", type=float, default=0.0, help="maximum noise amplitude A_n")
    u.add_argument("--jitter", type=float, default=0.0, help="maximum jitter tau_j (s)")
    u.add_argument("--bits", type=int, default=9)
    u.add_argument("--json", action="store_true")

    f = reg.subcommand(
        "analyze",
        "ufsook-ber",
        "UFSOOK SPACE/MARK bit error rate vs threshold (eq. 2.9-2.39)",
        _ufs,
    )
    f.add_argument("--n", type=int, required=True)
    f.add_argument("--fps", type=float, required=True)
    f.add_argument("--slip-frac", type=float, required=True, help="delta / T of each symbol")
    f.add_argument("--exposure-frac", type=float, required=True, help="S / T of each symbol")
    f.add_argument("--low", type=float, required=True)
    f.add_argument("--high", type=float, required=True)
    f.add_argument("--noise", type=float, default=0.0, help="noise standard deviation sigma")
    f.add_argument("--thresholds", required=True, help="a:b:step")
    f.add_argument("--plot", metavar="FILE.png", default=None)
    f.add_argument("--json", action="store_true")
    _register_range(reg)


def _register_range(reg) -> None:
    r = reg.subcommand(
        "analyze",
        "decoding-range",
        "how far a ring/dot beacon decodes, per fixture geometry and off-axis angle",
        _range,
    )
    r.add_argument(
        "--site", metavar="S", help="site.yaml: its fixture geometry (default: the default)"
    )
    r.add_argument(
        "--camera-model", metavar="C", help="camera.yaml (equidistant/KB f; default 185° 1280x1024)"
    )
    r.add_argument(
        "--gain", type=float, default=200.0, help="LSB of a pixel fully lit for the whole exposure"
    )
    r.add_argument("--read-noise", type=float, default=2.0, help="pixel noise sigma (LSB)")
    r.add_argument(
        "--snr", type=float, default=10.0, help="aperture swing / noise needed to decode"
    )
    r.add_argument("--json", action="store_true")


def _range(args: argparse.Namespace) -> int:
    from ringdot.analysis.decoding_range import range_table
    from ringdot.camera import equidistant
    from ringdot.errors import RingdotError
    from ringdot.site import Geometry

    geometry = Geometry()
    if args.site:
        from ringdot.formats.site import read_site

        geometry = read_site(args.site).geometry
    camera = equidistant(1280, 1024, 185.0)
    if args.camera_model:
        from ringdot.camera import load

        camera = load(args.camera_model)
    f_px = getattr(camera, "fx", None)
    if f_px is None:
        raise RingdotError(
            f"{args.camera_model}: decoding-range needs an equidistant / Kannala-Brandt model (fx)"
        )
    if not (args.gain > 0 and args.read_noise >= 0 and args.snr > 0):
        raise RingdotError("decoding-range: --gain and --snr must be positive, --read-noise >= 0")
    rows = range_table(
        {
            "site" if args.site else "default": (
                geometry.dot_diameter,
                geometry.ring_inner,
                geometry.ring_outer,
            )
        },
        float(f_px),
        gain=args.gain,
        read_noise=args.read_noise,
        snr=args.snr,
    )
    if args.json:
        print_json({"f_px": float(f_px), "rows": rows})
        return 0
    print(
        f"fixture: dot {geometry.dot_diameter * 100:g} cm, ring {geometry.ring_inner * 100:g}-"
        f"{geometry.ring_outer * 100:g} cm; f = {float(f_px):.1f} px/rad, gain {args.gain:g}, "
        f"noise {args.read_noise:g}, SNR {args.snr:g}"
    )
    print(f"{'angle deg':>10} {'range m':>9} {'detect m':>9} {'decode m':>9}")
    for r in rows:
        print(
            f"{r['angle_deg']:10.0f} {r['range_m']:9.2f} {r['detect_m']:9.2f} {r['decode_m']:9.2f}"
        )
    return 0


def _print(result: dict, as_json: bool) -> None:
    if as_json:
        print_json(result)
        return
    for k, v in result.items():
        if isinstance(v, float):
            print(f"{k:>22}: {v:.6g}")
        elif not isinstance(v, list):
            print(f"{k:>22}: {v}")


def _rup(args: argparse.Namespace) -> int:
    from ringdot.analysis.rupsook import design

    res = design(
        args.fps,
        args.bits,
        args.header,
        exposure_s=args.exposure,
        low=args.low,
        high=args.high,
        threshold_error=args.threshold_error,
        noise_max=args.noise_max,
        jitter_s=args.jitter,
        spb=args.spb,
        cam_freq_error_hz=args.cam_freq_error,
    )
    _print(res, args.json)
    return 0


def _ups(args: argparse.Namespace) -> int:
    from ringdot.analysis.upsook import outage

    res = outage(
        fps=args.fps,
        n=args.n,
        slip_s=args.slip,
        exposure_s=args.exposure,
        low=args.low,
        high=args.high,
        threshold=args.threshold,
        noise_max=args.noise_max,
        jitter_s=args.jitter,
        bits=args.bits,
    )
    _print(res, args.json)
    return 0


@writes("--plot")
def _ufs(args: argparse.Namespace) -> int:
    from ringdot.analysis.ufsook import ber_table
    from ringdot.sim.permap import parse_range

    q = parse_range(args.thresholds, "thresholds")
    res = ber_table(
        q,
        n=args.n,
        fps=args.fps,
        slip_frac=args.slip_frac,
        exposure_frac=args.exposure_frac,
        low=args.low,
        high=args.high,
        noise_sigma=args.noise,
    )
    if args.plot:
        _plot_ber(res, args.plot)
    if args.json:
        print_json(res)
    else:
        print(f"{'Q':>8} {'BER SPACE':>10} {'BER MARK':>10}")
        for row in zip(res["threshold"], res["ber_space"], res["ber_mark"], strict=False):
            print(f"{row[0]:8.3f} {row[1]:10.4f} {row[2]:10.4f}")
    return 0


def _plot_ber(res: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ringdot.fileio import save_figure

    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    ax.plot(res["threshold"], res["ber_space"], "g-", label="SPACE")
    ax.plot(res["threshold"], res["ber_mark"], "r-", label="MARK")
    ax.plot(res["threshold"], res["ber_mark_noise_free"], "r--", lw=0.8, label="MARK, no noise")
    ax.set_xlabel("threshold Q")
    ax.set_ylabel("BER")
    ax.legend()
    fig.tight_layout()
    try:
        save_figure(fig, path, dpi=fig.dpi)
    finally:
        plt.close(fig)
