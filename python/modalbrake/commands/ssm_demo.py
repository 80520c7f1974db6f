"""``modalbrake ssm-demo``: the distance-triggered brake (paper Fig. 1) in closed loop."""

from __future__ import annotations

import json

from .arguments import nonnegative_float, output_directory, positive_float


def add_parser(sub) -> None:
    p = sub.add_parser("ssm-demo", help="distance-triggered brake: ISO/TS 15066 separation in closed loop",
                       description="A person walks toward the moving Panda; every control cycle the predicted "
                                   "stop gives the protective separation distance S_p (ISO/TS 15066) and the "
                                   "brake triggers when the measured distance falls to it. Writes ssm_demo.png "
                                   "and ssm_demo.json; exits 1 if the robot was not at rest before the separation "
                                   "reached the intrusion distance C.")
    p.add_argument("--out", type=output_directory, required=True, help="output directory (created if missing)")
    p.add_argument("--trigger-delay", type=nonnegative_float, default=0.0,
                   help="brake this much later than the reaction time allows [s] (default 0; e.g. 0.2 shows "
                        "the check failing)")
    p.add_argument("--prediction-dt", type=positive_float, default=5e-3,
                   help="prediction grid of the trigger [s] (5e-3)")
    p.set_defaults(run=run)


def run(args) -> int:
    from dataclasses import replace

    from ..safety.ssm_demo import Scenario, SeparationViolationError, draw, run as simulate_demo, summary

    scenario = replace(Scenario(), trigger_delay=args.trigger_delay, prediction_dt=args.prediction_dt)
    result = simulate_demo(scenario)
    args.out.mkdir(parents=True, exist_ok=True)
    draw(result, args.out / "ssm_demo.png")
    numbers = summary(result)
    (args.out / "ssm_demo.json").write_text(json.dumps(numbers, indent=1))
    sep = numbers["separation_at_detection"]
    print(f"detection (d = S_p = {sep['S_p']:.3f} m) at {result.detection_time:.3f} s: S_h {sep['S_h']:.3f} + "
          f"S_r {sep['S_r']:.3f} + S_s {sep['S_s']:.3f} + C {sep['C']:.3f} + Z_d {sep['Z_d']:.3f} + "
          f"Z_r {sep['Z_r']:.3f} m (T_s {sep['T_s']:.3f} s)")
    rest = "never" if result.rest_time is None else f"{result.rest_time:.3f} s"
    print(f"brake at {result.trigger_time:.3f} s, at rest at {rest}, separation reaches C at "
          f"{result.intrusion_time:.3f} s; margin {result.margin:.3f} m")
    print(f"wrote {args.out / 'ssm_demo.png'}\nwrote {args.out / 'ssm_demo.json'}")
    try:
        result.verify()
    except SeparationViolationError as error:
        print(f"modalbrake: FAILED: {error}")
        return 1
    print("ok: the robot was at rest before the separation reached the intrusion distance")
    return 0
