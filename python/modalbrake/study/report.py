"""report.md of the braking study: the Table 1 analogue, per-setting results, and the
comparison with the paper, every statement computed from the measured records."""

from __future__ import annotations

import numpy as np

from ..machine import described
from .config import FIG8_SETTING, OPTIMAL, is_realtime

#: The paper's Table 1 (Hamad et al.), by this project's method names.
PAPER_TABLE1 = {
    OPTIMAL: dict(label="CasADi (optimal), Knitro", attainment=(1.0, 1.0), computation=(25.0, 32.0),
                  realtime="no (offline)"),
    "conservative": dict(label="proposed, consv. scaling", attainment=(0.26, 0.31), computation=(0.0, 1e-3),
                         realtime="yes"),
    "optimized": dict(label="proposed, opt. scaling", attainment=(0.43, 0.51), computation=(9e-3, 10e-3),
                      realtime="yes (online)"),
}

_FIGURE_TITLES = {
    "fig5": "Fig. 5: reference motions and the six triggers",
    "fig6": "Fig. 6: braking and computation times per setting",
    "fig7": "Fig. 7: braking time against stopping distance",
    "fig8": f"Fig. 8: torques and velocities, {FIG8_SETTING}",
    "ee_path": f"predicted against simulated end-effector path, {FIG8_SETTING}",
}


def render_report(result, files: dict) -> str:
    """The Markdown report; ``files`` maps figure keys (and results.json) to file names."""
    c = result.config
    lines = [
        "# Braking study: the paper's Sec. 4 in closed loop",
        "",
        "Franka Emika Panda (example-robot-data, Gaz et al. 2019 inertias, Franka FCI limits), joints 1, 2 "
        "and 4 moving, the others locked at the ready pose. Plant: full rigid-body dynamics of the reduced "
        f"Pinocchio model (articulated-body algorithm), RK4 with {c.substeps} sub-steps per {c.dt * 1e3:g} ms "
        "control period, torque held over the period and saturated at the torque limits. Before the trigger "
        f"computed torque with PD feedback (Kp = {c.kp:g} 1/s^2, Kd = {c.kd:g} 1/s) tracks the reference; "
        "at the trigger q, dq and the plant's actual ddq are measured and the stop is planned; then "
        "`tau_J = M(q) (ddq_b + Kp e + Kd de) + n(q, dq)` follows it. Rest: every |dq_j| below "
        f"{c.rest_threshold:g} rad/s from then on. NLP: {c.intervals} intervals, warm-started from the "
        "shortest real-time plan.",
        "",
        f"Wall time of the study: {result.wall_time:.1f} s{_machine(result.machine)}. Every number below is in "
        f"`{files.get('results.json', 'results.json')}`.",
        "",
    ]
    lines += [f"Note: {n}" for n in result.notes] + ([""] if result.notes else [])
    lines += _motions_section(result)
    lines += _table1_section(result)
    lines += _settings_section(result)
    lines += _comparison_section(result)
    lines += ["## Figures", ""]
    for key, title in _FIGURE_TITLES.items():
        if key in files:
            lines.append(f"- [{title}]({files[key]})")
    lines += ["", _definitions(c), ""]
    return "\n".join(lines)


# -- sections ---------------------------------------------------------------------------------


def _motions_section(result) -> list:
    lines = ["## Motions and settings", "",
             "| motion | cruise dq [rad/s] | t_acc / t_cruise / t_dec [s] | corner ramps [s] | plateau ddq [rad/s^2] | q_start -> q_end [rad] |",
             "|---|---|---|---|---|---|"]
    for m in result.motions:
        a, _ = m.ddq_plateau
        lines.append(f"| {m.name} | {_vec(m.dq_cruise)} | {m.t_acc:g} / {m.t_cruise:g} / {m.t_dec:g} | {m.t_ramp:g} "
                     f"| {_vec(a)} | {_vec(m.q_start)} -> {_vec(m.q_end)} |")
    lines += ["", "| setting | trigger [s] | dq at trigger [rad/s] | ddq at trigger [rad/s^2] | "
              "kinematic bound max_j dq_j/ddq_max_j [s] |", "|---|---|---|---|---|"]
    for s in result.settings:
        r = next((r for r in result.records if r["setting"] == s.name and r.get("success")), None)
        if r is None:
            lines.append(f"| {s.name} | {s.trigger_time:.3f} | - | - | - |")
            continue
        lines.append(f"| {s.name} | {s.trigger_time:.3f} | {_vec(r['trigger_dq'])} | {_vec(r['trigger_ddq'])} "
                     f"| {r['kinematic_bound']:.4f} |")
    return lines + [""]


def _table1_section(result) -> list:
    methods = result.methods
    by = {m: [r for r in result.records if r["method"] == m and r.get("success")] for m in methods}
    head = "| feature | " + " | ".join(methods) + " |"
    lines = ["## Table 1, measured", "",
             "Ranges are over the settings run; ratios are the largest over joints and over the stop.", "",
             head, "|---|" + "---|" * len(methods)]

    def row(name, cell):
        lines.append(f"| {name} | " + " | ".join(cell(m, by[m]) for m in methods) + " |")

    row("Minimum-time attainment T_optimal/T_method (simulated)", lambda m, rs: _range(rs, "attainment", _pct))
    row("same, planned durations", lambda m, rs: _range(rs, "planned_attainment", _pct))
    row("Braking time (simulated) [s]", lambda m, rs: _range(rs, "braking_time", "{:.3f}".format))
    row("Stopping distance: EE path length [m]", lambda m, rs: _range(rs, "ee_path_length", "{:.3f}".format))
    row("EE displacement [m]", lambda m, rs: _range(rs, "ee_displacement", "{:.3f}".format))
    row("Computation time", lambda m, rs: _range(rs, "computation_time", _seconds))
    row("Real-time control", lambda m, rs: _realtime_cell(m, rs, result.config.dt))
    row("Trajectory prediction: max abs rest-time error", lambda m, rs: _max_abs(rs, "rest_time_error", _seconds))
    row("max EE path deviation (sim. vs predicted)", lambda m, rs: _max_abs(rs, "ee_path_deviation", _meters))
    row("max final joint position error [rad]", lambda m, rs: _max_abs(rs, "final_q_error", "{:.1e}".format))
    row("max abs stopping-distance error (path length)", lambda m, rs: _max_abs(rs, "path_length_error", _meters))
    for key, label in (("tau_ratio", "max abs tau_J / tau_max"), ("dtau_ratio", "max abs dtau_J/dt / dtau_max"),
                       ("dtau_compensated_ratio", "same, compensated torque tau_J - n"),
                       ("planned_dtau_ratio", "same, the stop's own torque (sample().tau)"),
                       ("dq_ratio", "max abs dq / dq_max"), ("ddq_ratio", "max abs ddq / ddq_max"),
                       ("jerk_ratio", "max abs jerk / dddq_max")):
        row(label, lambda m, rs, key=key: _max_abs(rs, key, "{:.3f}".format))
    row("max excursion beyond [q_min, q_max] [rad]", lambda m, rs: _max_abs(rs, "q_excess", "{:.3f}".format))
    row("saturated cycles (all settings)", lambda m, rs: str(sum(r["saturated_cycles"] for r in rs)) if rs else "-")
    row("plan flags", lambda m, rs: _flags(rs))
    failed = [r for r in result.records if not r.get("success")]
    lines.append("")
    for r in failed:
        lines.append(f"Failed: {r['method']} at {r['setting']}: {r.get('status')}.")
    return lines + ([""] if failed else [])


def _settings_section(result) -> list:
    lines = ["## Per setting", "",
             "| setting | method | T sim [s] | T plan [s] | attainment | EE path [m] | EE disp. [m] | computation "
             "| rest-time error | dtau ratio | flags |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in result.settings:
        for m in result.methods:
            r = result.record(s.name, m)
            if r is None:
                continue
            if not r.get("success"):
                lines.append(f"| {s.name} | {m} | failed: {r.get('status')} |  |  |  |  |  |  |  |  |")
                continue
            att = _pct(r["attainment"]) if r.get("attainment") is not None else "-"
            lines.append(f"| {s.name} | {m} | {r['braking_time']:.4f} | {r['planned_duration']:.4f} | {att} "
                         f"| {r['ee_path_length']:.4f} | {r['ee_displacement']:.4f} | {_seconds(r['computation_time'])} "
                         f"| {_seconds(r['rest_time_error'])} | {r['dtau_ratio']:.3f} | {', '.join(r['flags']) or '-'} |")
    return lines + [""]


def _comparison_section(result) -> list:
    """How the measured numbers compare with the paper's Table 1, and what explains the differences."""
    ok = [r for r in result.records if r.get("success")]
    by = {m: [r for r in ok if r["method"] == m] for m in result.methods}
    text = ["## Comparison with the paper's Table 1", ""]

    # Attainment of the paper's two methods.
    for m in ("conservative", "optimized"):
        paper = PAPER_TABLE1[m]
        values = [r["attainment"] for r in by.get(m, []) if r.get("attainment") is not None]
        if not values:
            text.append(f"- **{m}** ({paper['label']}): no attainment measured (no optimal reference).")
            continue
        lo, hi = min(values), max(values)
        p_lo, p_hi = paper["attainment"]
        relation = ("above" if lo > p_hi else "below" if hi < p_lo else "overlapping")
        text.append(f"- **{m}** ({paper['label']}): minimum-time attainment {_pct(lo)}-{_pct(hi)}, "
                    f"{relation} the paper's {_pct(p_lo)}-{_pct(p_hi)}.")
    for m in result.methods:
        if m in PAPER_TABLE1:
            continue
        values = [r["attainment"] for r in by[m] if r.get("attainment") is not None]
        if values:
            text.append(f"- **{m}** (not in the paper): {_pct(min(values))}-{_pct(max(values))}.")
    text.append("")

    explanations = []
    # What decides the optimum, and how much of it each method's box uses.
    usage = ", ".join(f"`{m}` {max(r['ddq_ratio'] for r in by[m]):.2f}" for m in result.methods
                      if m != OPTIMAL and by.get(m))
    opt = by.get(OPTIMAL, [])
    if opt:
        gaps = [r["braking_time"] / r["kinematic_bound"] - 1 for r in opt if r["kinematic_bound"] > 0]
        tau = max(r["tau_ratio"] for r in opt)
        ddq = max(r["ddq_ratio"] for r in opt)
        dtau = max(r["planned_dtau_ratio"] for r in opt)
        decided = ("the acceleration limits decide the optimum, the torque limit does not" if tau < 0.9 <= ddq
                   else "torque and acceleration limits both bind" if tau >= 0.9 else
                   "the optimum is set by the jerk and torque-rate ramps more than by any limit plateau")
        explanations.append(
            f"The optimal stop lasts {_pct(min(gaps), sign=True)} to {_pct(max(gaps), sign=True)} longer than the "
            f"kinematic bound max_j |dq_j| / ddq_max_j and uses up to {ddq:.2f} of ddq_max, {dtau:.2f} of dtau_max "
            f"(its own torque) but only {tau:.2f} of tau_max: {decided}. A method's attainment then follows "
            "how much of ddq_max it lets the joints use" + (f"; at most, in any setting: {usage}." if usage
                                                                          else "."))
    elif usage:
        explanations.append(f"Largest |ddq| / ddq_max in any setting: {usage}.")

    # The paper's observation on the acceleration phase (Fig. 6): same speed at mid-acc and mid-dec.
    phase_notes = []
    for m in result.methods:
        pairs = []
        for motion in sorted({r["motion"] for r in by.get(m, [])}):
            acc = next((r for r in by[m] if r["motion"] == motion and r["phase"] == "acc"), None)
            dec = next((r for r in by[m] if r["motion"] == motion and r["phase"] == "dec"), None)
            if acc and dec:
                pairs.append((motion, acc["braking_time"] / dec["braking_time"]))
        if pairs:
            phase_notes.append(f"`{m}` " + ", ".join(f"{ratio:.2f} (motion {k})" for k, ratio in pairs))
    if phase_notes:
        explanations.append(
            "The paper finds braking during acceleration slower than during deceleration. The triggers in the "
            "middle of the two phases see the same speed with opposite accelerations, so T(acc) / T(dec) isolates "
            "that effect: " + "; ".join(phase_notes) + ". A ratio above 1 agrees with the paper (the stop first "
            "reverses the acceleration); below 1 it does not.")

    # Computation time.
    for m in result.methods:
        if m not in PAPER_TABLE1 or not by.get(m):
            continue
        times = [r["computation_time"] for r in by[m]]
        p_lo, p_hi = PAPER_TABLE1[m]["computation"]
        ours = f"{_seconds(min(times))}-{_seconds(max(times))}"
        if m == "conservative":
            verdict = ("within the paper's \u226a1 ms" if max(times) < 1e-3 else "above the paper's \u226a1 ms")
            explanations.append(f"`conservative` plans in {ours}, {verdict}.")
        elif m == "optimized":
            factor = p_lo / float(np.median(times))
            explanations.append(
                f"`optimized` plans in {ours} against the paper's 9-10 ms for its limits alone: {factor:.0f}x faster, "
                "because the volume-maximal modal box is a small convex program solved by a primal-dual "
                "interior-point method in the C++ core (docs/modal_limits.md); the paper does not say how its time was spent.")
        elif m == OPTIMAL:
            iters = [r.get("iterations") for r in by[m] if r.get("iterations") is not None]
            explanations.append(
                f"The NLP solves in {ours} against the paper's 25-32 s: IPOPT with an exact Hessian on "
                f"{result.config.intervals} intervals, built once and warm-started from the shortest real-time plan"
                + (f" ({min(iters)}-{max(iters)} iterations)" if iters else "")
                + "; the paper used Knitro with a grid and start it does not give.")

    # Torque rate: what the stop promised against the robot, split into its two causes.
    for m in result.methods:
        rs = by.get(m, [])
        if not rs:
            continue
        measured = max(r["dtau_ratio"] for r in rs)
        if measured <= 1.0 + 1e-3:
            continue
        planned = max(r["planned_dtau_ratio"] for r in rs)
        compensated = max(r["dtau_compensated_ratio"] for r in rs)
        over = [r for r in rs if r["dtau_ratio"] > 1.0 + 1e-3]
        where = ", ".join(f"{r['setting']} at t/T = {r['dtau_peak_time'] / r['planned_duration']:.2f}" for r in over)
        causes = []
        if compensated > planned + 1e-2:
            causes.append(f"the compensated torque M(q) ddq reached {compensated:.2f}: "
                          + ("a BrakePlan bounds d(M(q0) ddq)/dt with M frozen at the trigger (Assumption 1), and "
                             "M(q) has changed by the time the jerk is large" if is_realtime(m) else
                             "the NLP bounds the torque rate at its grid nodes only"))
        if measured > compensated + 1e-2:
            causes.append(f"the rate of n(q, dq) = C dq + g adds the rest ({compensated:.2f} -> {measured:.2f}): the "
                          "stop's torque bounds take n at the trigger (Assumption 1), its rate is budgeted nowhere")
        explanations.append(
            f"`{m}`: the rate of the applied torque reached {measured:.2f} of dtau_max ({where}); the stop's own "
            f"torque stays at {planned:.2f} of it. " + _sentence("; ".join(causes) or "the difference is below 1 %"))

    # The paper's Fig. 8 remark: only joint 2 used about half of its torque.
    fig8 = [r for r in ok if r["setting"] == FIG8_SETTING]
    if fig8:
        parts = [f"`{r['method']}` " + "/".join(f"{x:.2f}" for x in r["tau_ratio_per_joint"]) for r in fig8]
        explanations.append(
            f"At {FIG8_SETTING} the paper reports that only joint 2 used about half of its torque. Here the largest "
            "|tau_J| / tau_max of joints 1/2/4 is " + "; ".join(parts) + " (gravity on joint 2 included).")

    explanations.append(
        "What the report cannot settle: the paper gives its motions only as a figure, so the settings here "
        "(documented above) are not its states; and its conservative method is the printed Algorithm 1, whose "
        "two defects (docs/paper.md) are fixed here, which changes its boxes.")
    text += [f"- {e}" for e in explanations]
    return text + [""]


def _machine(m: dict) -> str:
    """", on DATE, CPU ...; ... load average ..." of the run, or nothing if it was not recorded."""
    if not m:
        return ""
    return f", on {m['date']}, {described(m)} at the start"


def _definitions(c) -> str:
    return ("Definitions: braking time = trigger to rest (simulated, interpolated between 1 ms samples); "
            "attainment = T_optimal / T_method per setting with both times simulated ('planned': the stops' "
            "durations); stopping distance = end-effector path length (arc) from the trigger to the end of the run, "
            "displacement = straight line; computation time = median wall time of the planner call at the trigger "
            f"state (real-time methods, {c.timing_repeats} calls; in the loop it is measured once more as "
            "`plan_wall_time`), IPOPT's solve time for the NLP; rest-time error = simulated minus predicted time "
            "at which every |dq_j| stays below the rest threshold; EE path deviation = max over the stop of "
            "|p_sim(t) - p_pred(t)|; torque rate = change of the applied torque per control period, including "
            "the step from the last task command to the first brake command.")


# -- formatting -------------------------------------------------------------------------------


def _values(records, key):
    return [r[key] for r in records if r.get(key) is not None and np.isfinite(r[key])]


def _range(records, key, fmt) -> str:
    values = _values(records, key)
    if not values:
        return "-"
    lo, hi = min(values), max(values)
    return fmt(lo) if np.isclose(lo, hi, rtol=1e-12, atol=0) else f"{fmt(lo)}-{fmt(hi)}"


def _max_abs(records, key, fmt) -> str:
    values = _values(records, key)
    return fmt(max(abs(v) for v in values)) if values else "-"


def _realtime_cell(method, records, dt) -> str:
    if not is_realtime(method):
        return "no (offline)"
    worst = max((r["computation_time_p90"] for r in records), default=float("nan"))
    fits = "within" if worst < dt else "beyond"
    return f"yes (C++ core): 90th percentile of the calls {_seconds(worst)}, {fits} the {_seconds(dt)} cycle"


def _flags(records) -> str:
    flags = sorted({f for r in records for f in r["flags"]})
    if not flags:
        return "none"
    return ", ".join(f"{f} ({sum(f in r['flags'] for r in records)})" for f in flags)


def _pct(x, sign: bool = False) -> str:
    return f"{100 * x:+.1f} %" if sign else f"{100 * x:.0f} %"


def _seconds(x) -> str:
    if x is None or not np.isfinite(x):
        return "-"
    a = abs(x)
    if a >= 1:
        return f"{x:.2f} s"
    if a >= 1e-3:
        return f"{x * 1e3:.3g} ms"
    return f"{x * 1e6:.3g} us"


def _meters(x) -> str:
    a = abs(x)
    if a >= 1e-2:
        return f"{x:.3f} m"
    if a >= 1e-5:
        return f"{x * 1e3:.3f} mm"
    return f"{x * 1e6:.2f} um"


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:] + "."


def _vec(v) -> str:
    return "[" + ", ".join(f"{x:.3f}" for x in v) + "]"
