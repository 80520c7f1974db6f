"""What bench/attainment.py measured on each robot and payload, and how it prints it: the
per-setting table, the markdown table over every setting (docs/results.md), the README's
compact table and the worst states."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .attainment_settings import Setting

TARGET = 0.97
MODEL_METHODS = ("direct", "critical")  # the methods robot.plan plans with the model


@dataclass
class MethodRow:
    """One method on one setting, over the states the NLP solved (arrays in their order)."""

    name: str
    attainment: np.ndarray
    rate_use: Optional[np.ndarray] = None   # Ruckig's frozen-M torque-rate use
    flagged: Optional[np.ndarray] = None    # bool: the plan has a flag
    flagged_clean: int = 0                  # flagged where the NLP's stop is within every limit
    torque_ratio: Optional[np.ndarray] = None
    rate_ratio: Optional[np.ndarray] = None
    frozen: bool = False                    # planned with M, Mdot, n at the trigger (no model)
    entry_share: Optional[np.ndarray] = None  # a critical plan's entry / its duration (NaN: not critical)


@dataclass
class SettingResult:
    setting: Setting
    dofs: int
    torque_interface: str
    indices: np.ndarray       # seeded-sequence index of every solved state
    redrawn: int
    failures: int
    nlp_flagged: int          # solved, but the NLP's stop has a flag (checked on its own fine grid)
    rows: list


def print_setting(r: SettingResult) -> None:
    print(f"NLP: {len(r.indices)} solved, {r.failures} failed (left out), {r.nlp_flagged} solved stops flagged")
    print(f"{'method':<13} {'median':>7} {'p5':>7} {'min':>7} {'>= 97 %':>8}  torque-rate use (median / max)"
          f"  | with the model: flagged (NLP clean), max torque / limit, max rate / limit")
    for row in r.rows:
        a = row.attainment
        use = row.rate_use
        extra = f"{np.median(use):.2f} / {np.max(use):.2f}" if use is not None else "<= 1 by construction"
        model = (f"  | {np.count_nonzero(row.flagged)} ({row.flagged_clean}), {np.max(row.torque_ratio):.4f}, "
                 f"{np.max(row.rate_ratio):.4f}" if row.flagged is not None else "")
        print(f"{row.name:<13} {np.median(a):7.3f} {np.percentile(a, 5):7.3f} {np.min(a):7.3f} "
              f"{np.mean(a >= TARGET):8.1%}  {extra:<22}{model}", flush=True)


def print_losses(r: SettingResult, method: str) -> None:
    """Every state where ``method`` stays below TARGET, with its entry's share of the stop
    and every row planned with M frozen at the trigger there, and how many of those states
    each of them brings to TARGET."""
    row = next(x for x in r.rows if x.name == method)
    frozen = [x for x in r.rows if x.frozen]
    below = row.attainment < TARGET
    print(f"\n{method} below {TARGET:.0%} on {np.count_nonzero(below)} of {row.attainment.size} states; "
          f"T_opt / T there:")
    for k in np.flatnonzero(below):
        print(f"  #{r.indices[k]}: {method} {row.attainment[k]:.3f} (entry {row.entry_share[k]:.1%} of the stop)"
              + "".join(f", {x.name} {x.attainment[k]:.3f}" for x in frozen))
    for x in frozen:
        print(f"  {x.name} at or above {TARGET:.0%} on {np.count_nonzero(x.attainment[below] >= TARGET)} of them")
    shares = [np.nanmedian(row.entry_share[kept]) if np.any(np.isfinite(row.entry_share[kept])) else np.nan
              for kept in (below, ~below)]
    print(f"  the entry's median share of the critical stops: {shares[0]:.1%} below {TARGET:.0%}, "
          f"{shares[1]:.1%} at or above")


def largest(row: MethodRow, ratios: np.ndarray) -> str:
    """The largest of ``ratios`` over every plan of ``row``, and in brackets over its unflagged plans."""
    unflagged = ratios[~row.flagged]
    return f"{np.max(ratios):.4f} ({np.max(unflagged):.4f})" if unflagged.size else f"{np.max(ratios):.4f} (-)"


def print_summary(results: list) -> None:
    """The markdown table over every setting (MODEL_METHODS) and the worst states."""
    print("\n| robot | payload | method | states | NLP failed | median | p5 | min | >= 97 % | flagged "
          "(NLP clean) | max torque / limit (unflagged) | max rate / limit (unflagged) |")
    print("|---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|")
    for r in results:
        for row in (x for x in r.rows if x.name in MODEL_METHODS):
            a = row.attainment
            print(f"| {r.setting.label} | {r.setting.payload_label} | {row.name} | {len(a)} | {r.failures} | "
                  f"{np.median(a):.3f} | {np.percentile(a, 5):.3f} | {np.min(a):.3f} | {np.mean(a >= TARGET):.1%} | "
                  f"{np.count_nonzero(row.flagged)} ({row.flagged_clean}) | {largest(row, row.torque_ratio)} | "
                  f"{largest(row, row.rate_ratio)} |")
    print_compact(results, "critical")
    print("\nWorst states (index in the seeded sequence of the setting; T_opt / T, torque / limit, rate / limit):")
    for r in results:
        for row in (x for x in r.rows if x.name in MODEL_METHODS):
            worst = {"attainment": int(np.argmin(row.attainment)), "torque": int(np.argmax(row.torque_ratio)),
                     "rate": int(np.argmax(row.rate_ratio))}
            text = "; ".join(f"{what} #{r.indices[k]} ({row.attainment[k]:.3f}, {row.torque_ratio[k]:.4f}, "
                             f"{row.rate_ratio[k]:.4f}{', flagged' if row.flagged[k] else ''})"
                             for what, k in worst.items())
            print(f"{r.setting.label}, {r.setting.payload_label}, {row.name}: {text}")


def print_compact(results: list, method: str) -> None:
    """The README's table: one row per robot, ``method``'s median / p5 / min of T_opt / T
    per payload, and its largest torque and rate ratios over the payloads, of every plan
    and of the unflagged ones."""
    robots = list(dict.fromkeys(r.setting.label for r in results))
    payloads = list(dict.fromkeys(r.setting.payload for r in results))
    print(f"\n{method}, T_opt / T median / p5 / min:")
    print("| robot | " + " | ".join(f"{p:g} kg" for p in payloads) + " | max torque, rate / limit | unflagged |")
    print("|---|" + "---|" * len(payloads) + "---|---|")
    for label in robots:
        cells, torque, rate = [], np.zeros(2), np.zeros(2)  # (every plan, the unflagged ones)
        for p in payloads:
            r = next((x for x in results if x.setting.label == label and x.setting.payload == p), None)
            row = None if r is None else next(x for x in r.rows if x.name == method)
            if row is None:
                cells.append("-")
                continue
            a = row.attainment
            cells.append(f"{np.median(a):.3f} / {np.percentile(a, 5):.3f} / {np.min(a):.3f}"
                         + ("" if r.setting.payload == r.setting.requested else " (rated)"))
            kept = ~row.flagged
            torque = np.maximum(torque, [np.max(row.torque_ratio), np.max(row.torque_ratio[kept], initial=0.0)])
            rate = np.maximum(rate, [np.max(row.rate_ratio), np.max(row.rate_ratio[kept], initial=0.0)])
        print(f"| {label} | " + " | ".join(cells) + f" | {torque[0]:.4f}, {rate[0]:.4f} | "
              f"{torque[1]:.4f}, {rate[1]:.4f} |")
