"""`compare BASELINE CANDIDATE`: hold one recording of a target stream against
another (two builds, two configs, two robots), answer by answer, matched by
target seq: the largest configuration difference, status changes, and the
change of each latency stage's p50 and p99 with a bootstrap confidence
interval, so that noise is not called a regression."""
import json
import os

import numpy as np

from . import ReplayError
from .answers import STAGES, match, stages
from .kinematics import bending_distance
from .lcmtypes import STATUS_NAMES, configuration_t



# Fewer answers than this on a side: the change is shown, but no interval is
# drawn and no gate judges it (a bootstrap of one sample is that sample).
MIN_LATENCY_SAMPLES = 10


def bootstrap_diff(a, b, q, rounds=1000, seed=0):
    """Percentile q of b minus that of a, with a 95 % bootstrap interval (each
    sample resampled with replacement); the interval is None below
    MIN_LATENCY_SAMPLES on either side."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size == 0 or b.size == 0:
        return None
    pa, pb = float(np.percentile(a, q)), float(np.percentile(b, q))
    out = {"base": pa, "candidate": pb, "change": pb - pa, "ci95": None}
    if min(a.size, b.size) < MIN_LATENCY_SAMPLES:
        return out
    rng = np.random.default_rng(seed)
    # In chunks of rounds: at most about 2^23 indices at once (64 MB), not
    # rounds x n (4.8 GB for a 10-minute 1 kHz run).
    per_chunk = max(1, (1 << 23) // max(a.size, b.size))
    d = np.empty(rounds)
    for k in range(0, rounds, per_chunk):
        r = min(per_chunk, rounds - k)
        ia = rng.integers(0, a.size, (r, a.size))
        ib = rng.integers(0, b.size, (r, b.size))
        d[k:k + r] = np.percentile(b[ib], q, axis=1) - np.percentile(a[ia], q, axis=1)
    lo, hi = np.percentile(d, [2.5, 97.5])
    out["ci95"] = [float(lo), float(hi)]
    return out


def _largest_relative_delay(ta: dict, tb: dict) -> float:
    """The largest difference of two runs' times of their common keys, each
    from the first common key's (in the times' own unit); 0 with fewer than
    two in common."""
    common = sorted(set(ta) & set(tb))
    if len(common) < 2:
        return 0.0
    a = np.array([ta[k] for k in common], dtype=float)
    b = np.array([tb[k] for k in common], dtype=float)
    return float(np.max(np.abs((a - a[0]) - (b - b[0]))))


def target_timing_difference_s(base, cand) -> float:
    """[s] The largest difference between the two recordings' target timing:
    each common target's send time from the first common one, baseline minus
    candidate. With motion caps an answer depends on where the arm was when
    its target came, so this is how far apart the two runs' paths may be by
    timing alone (a busy machine delays a sender by milliseconds)."""
    def sent(rec):
        return {seq: t for seq, (t, _) in rec[0].items()}
    return _largest_relative_delay(sent(base), sent(cand)) * 1e-6


def decision_timing_difference_s(base, cand, rate_hz) -> float:
    """[s] The largest difference between the two recordings in when the
    daemon took each common target: the tick of the first configuration that
    names it, from the first common one's, as periods of `rate_hz`. A daemon
    starved by a busy machine takes a target ticks later than its sender's
    timing shows."""
    def first_tick(rec):
        out = {}
        for _, c in rec[1]:
            if c.target_seq >= 0 and c.target_seq not in out:
                out[c.target_seq] = c.tick
        return out
    if not rate_hz:
        return 0.0
    return _largest_relative_delay(first_tick(base), first_tick(cand)) / rate_hz


def _config_diff(a, b, limits):
    db, dl = 0.0, 0.0
    for i in range(3):
        db = max(db, bending_distance(a, b, i))
        dl = max(dl, abs(a.length[i] - b.length[i]))
    return db, dl


def compare(base, cand, limits):
    """base, cand: (targets, configs, statuses, meta) from report.load_recording."""
    bt, bc = base[0], base[1]
    ct, cc = cand[0], cand[1]
    common = sorted(set(bt) & set(ct))
    if not common:
        raise ReplayError("the recordings share no target seq: they are not of the same stream")
    ba, ca = match(bt, bc), match(ct, cc)
    changes, deadlines, worst_b, worst_l = [], [], (0.0, None), (0.0, None)
    undecided = 0
    for seq in common:
        fa, oka = (ba[seq].first, ba[seq].ok) if seq in ba else (None, None)
        fb, okb = (ca[seq].first, ca[seq].ok) if seq in ca else (None, None)
        sa = "OK" if oka is not None else (STATUS_NAMES.get(fa.status, str(fa.status)) if fa else "none")
        sb = "OK" if okb is not None else (STATUS_NAMES.get(fb.status, str(fb.status)) if fb else "none")
        if "MOVING" in (sa, sb):
            # With motion caps a target that a newer one replaced while the
            # arm was still on its way was never decided on that side (which
            # one is, is timing): not a change of what the daemon decided.
            undecided += 1
            continue
        if sa != sb:
            # A solve that ran out of its time budget on one side only is a
            # deadline change (timing: the host stalled, or the solver got
            # slower), counted and gated apart from a change of answer.
            (deadlines if "BUDGET_EXCEEDED" in (sa, sb) else changes).append({"seq": seq, "base": sa, "candidate": sb})
        if oka is not None and okb is not None:
            ma = bool(oka.certificate & configuration_t.CERTIFIED_MINIMAL)
            mb = bool(okb.certificate & configuration_t.CERTIFIED_MINIMAL)
            if oka.certificate and okb.certificate and ma != mb:
                # One answer is a search cut by the solve budget (exact and
                # within limits, not certified minimal): timing, like a
                # BUDGET_EXCEEDED on one side, and its answer may differ.
                # (0 means no solve ran on that answer's tick, e.g. a slew
                # that arrived: nothing to compare.)
                deadlines.append({"seq": seq, "base": "OK" if ma else "OK (not minimal)",
                                  "candidate": "OK" if mb else "OK (not minimal)"})
                continue
            db, dl = _config_diff(oka, okb, limits)
            if db > worst_b[0]:
                worst_b = (db, seq)
            if dl > worst_l[0]:
                worst_l = (dl, seq)
    # Actuators, where both recordings have them: the largest difference of a
    # length between the commands of the answers matched above (by tick).
    act_diff = None
    ab = {a.tick: a for _, a in (base[3] or {}).get("_actuators", [])}
    ac = {a.tick: a for _, a in (cand[3] or {}).get("_actuators", [])}
    if ab and ac:
        act_diff = {"value": 0.0, "seq": None}
        for seq in common:
            oka, okb = (ba[seq].ok if seq in ba else None), (ca[seq].ok if seq in ca else None)
            if oka is None or okb is None or oka.tick not in ab or okb.tick not in ac:
                continue
            x, y = ab[oka.tick], ac[okb.tick]
            if x.count == y.count and x.count:
                d = max(abs(p - q) for p, q in zip(x.length, y.length))
                if d > act_diff["value"]:
                    act_diff = {"value": d, "seq": seq}
    sb_, sc_ = stages(bt, ba), stages(ct, ca)
    latency = {}
    for k in STAGES:
        a, b = list(sb_[k].values()), list(sc_[k].values())
        latency[k] = {"p50": bootstrap_diff(a, b, 50), "p99": bootstrap_diff(a, b, 99), "n": [len(a), len(b)]}
    return {"targets": {"base": len(bt), "candidate": len(ct), "common": len(common)},
            "largest_bending_difference_rad": {"value": worst_b[0], "seq": worst_b[1]},
            "largest_length_difference_m": {"value": worst_l[0], "seq": worst_l[1]},
            "largest_actuator_difference_m": act_diff,
            "status_changes": changes, "deadline_changes": deadlines, "undecided_while_moving": undecided,
            "latency_us": latency}


def gates(r, max_bending_diff, max_length_diff, max_status_changes, max_p50_increase_us, max_p99_increase_us,
          max_deadline_changes=0):
    """Failures past the thresholds. A latency stage regresses only when the
    whole 95 % interval of its change lies above the threshold."""
    out = []
    b, l = r["largest_bending_difference_rad"], r["largest_length_difference_m"]
    if b["value"] > max_bending_diff:
        out.append(f"bending vector differs by {b['value']:.3g} rad at seq {b['seq']} (> {max_bending_diff:g})")
    if l["value"] > max_length_diff:
        out.append(f"length differs by {l['value']:.3g} m at seq {l['seq']} (> {max_length_diff:g})")
    a = r.get("largest_actuator_difference_m")
    if a and a["value"] > max_length_diff:
        out.append(f"an actuator length differs by {a['value']:.3g} m at seq {a['seq']} (> {max_length_diff:g})")
    if len(r["status_changes"]) > max_status_changes:
        shown = ", ".join(f"{c['seq']}: {c['base']} -> {c['candidate']}" for c in r["status_changes"][:5])
        out.append(f"{len(r['status_changes'])} status changes (> {max_status_changes}): {shown}")
    dl = r.get("deadline_changes", [])
    if len(dl) > max_deadline_changes:
        shown = ", ".join(f"{c['seq']}: {c['base']} -> {c['candidate']}" for c in dl[:5])
        out.append(f"{len(dl)} deadline changes (> {max_deadline_changes}): {shown}")
    for q, limit in (("p50", max_p50_increase_us), ("p99", max_p99_increase_us)):
        if limit is None:
            continue
        for stage, d in r["latency_us"].items():
            if d[q] and d[q]["ci95"] and d[q]["ci95"][0] > limit:
                out.append(f"{stage} {q} rose by {d[q]['change']:.1f} us (95 % interval {d[q]['ci95'][0]:.1f} to "
                           f"{d[q]['ci95'][1]:.1f} us, > {limit:g} us)")
    return out


def format_table(r):
    t = r["targets"]
    b, l = r["largest_bending_difference_rad"], r["largest_length_difference_m"]
    lines = [f"targets: baseline {t['base']}, candidate {t['candidate']}, matched by seq {t['common']}",
             f"largest configuration difference: bending vector {b['value']:.3g} rad (seq {b['seq']}), "
             f"length {l['value']:.3g} m (seq {l['seq']})"
             + (f", actuator {r['largest_actuator_difference_m']['value']:.3g} m (seq {r['largest_actuator_difference_m']['seq']})"
                if r.get("largest_actuator_difference_m") else ""),
             f"status changes: {len(r['status_changes'])}"
             + "".join(f"\n  seq {c['seq']}: {c['base']} -> {c['candidate']}" for c in r["status_changes"][:10])
             + ("\n  ..." if len(r["status_changes"]) > 10 else ""),
             f"undecided on one side (replaced while MOVING, with motion caps: timing): {r.get('undecided_while_moving', 0)}",
             f"deadline changes (BUDGET_EXCEEDED, or an answer not certified minimal, on one side): {len(r.get('deadline_changes', []))}"
             + "".join(f"\n  seq {c['seq']}: {c['base']} -> {c['candidate']}" for c in r.get("deadline_changes", [])[:10]),
             f"{'latency change [us]':<22}{'n base/cand':>14}{'p50 base':>11}{'p50 cand':>11}{'change':>10}"
             f"{'95% CI':>22}{'p99 base':>11}{'p99 cand':>11}{'change':>10}{'95% CI':>22}"]
    f = lambda v: f"{v:.1f}" if abs(v) < 1e6 else f"{v:.3e}"
    for stage, d in r["latency_us"].items():
        row = f"{stage:<22}{'/'.join(map(str, d['n'])):>14}"
        for q in ("p50", "p99"):
            x = d[q]
            ci = ("[" + f(x["ci95"][0]) + ", " + f(x["ci95"][1]) + "]") if x and x["ci95"] else "too few to judge"
            row += (f"{f(x['base']):>11}{f(x['candidate']):>11}{f(x['change']):>10}{ci:>22}") if x else f"{'-':>54}"
        lines.append(row)
    return "\n".join(lines)


def plot(r, base, cand, outdir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(outdir, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, rec in (("baseline", base), ("candidate", cand)):
        e2e = np.sort(list(stages(rec[0], match(rec[0], rec[1]))["end_to_end"].values()))
        if e2e.size:
            ax.plot(e2e, np.arange(1, e2e.size + 1) / e2e.size, label=label)
    ax.set_xscale("log")
    ax.set_xlabel("end-to-end latency [us]")
    ax.set_ylabel("fraction of OK answers")
    ax.legend()
    path = os.path.join(outdir, "compare_latency_cdf.png")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def write_json(r, path):
    with open(path, "w") as f:
        json.dump(r, f, indent=1)
