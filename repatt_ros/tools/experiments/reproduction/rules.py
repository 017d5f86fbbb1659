"""The rules the reproduction report decides by, frozen and with their history (issue 32 items 1, 2).

``config/claims.yaml`` holds the rules (``rules``: the bands per quoted number, the
equivalence band, the censoring limit, the precision plan and the rules' text) beside the
claims.  :func:`rules_hash` is the sha256 of their canonical JSON (keys sorted, no
spaces), printed in the report; ``history`` lists every rule set so far, each with the
commit it came in, what changed and why, and the labels it gave on the committed tables
(the present set's labels are computed).  :func:`history_problems` names what is wrong
with the history (``test_reproduction_rules`` fails on any): the present rules' hash is
not the last entry's (the rules changed without a new entry), or an entry lacks a field.

The band-sensitivity table (:func:`band_sensitivity_lines`) re-evaluates every check whose
outcome depends on a band at each band of ``rules.band_sensitivity``.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import yaml

from repatt_ros.core.params import config_dir
from repatt_ros.tools.experiments.reproduction import checks as rcheck
from repatt_ros.tools.experiments.reproduction.checks import (
    BAND_KEY, claim_verdict, evaluate, md_table, outcome_text, part_verdict)

#: what every history entry states (the last one, the present set, has no stored labels)
HISTORY_FIELDS = ("set", "commit", "changed", "why", "written")


def load_doc(path=None) -> dict:
    """Return the whole of ``config/claims.yaml`` (rules, history, claims)."""
    path = Path(path) if path else config_dir() / "claims.yaml"
    return yaml.safe_load(path.read_text())


def rules_hash(rules: dict) -> str:
    """Return the sha256 (hex) of ``rules`` as canonical JSON: keys sorted, no spaces, UTF-8."""
    text = json.dumps(rules, sort_keys=True, ensure_ascii=False, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def code_problems(rules: dict) -> list[str]:
    """Name every rule whose number the code does not use (the code's constants are the defaults)."""
    out = []
    for key, const in (("alpha", rcheck.ALPHA), ("band", rcheck.TOLERANCE),
                       ("equivalence", rcheck.EQUIVALENCE), ("censored_max", rcheck.CENSORED_MAX)):
        if key in rules and float(rules[key]) != const:
            out.append(f"rules.{key} is {rules[key]}, the code's default {const}")
    return out


def history_problems(doc: dict) -> list[str]:
    """Return why the history does not tell the present rules (empty when it does)."""
    rules, history = doc.get("rules") or {}, doc.get("history") or []
    if not history:
        return ["config/claims.yaml has no history of its rule sets"]
    out = []
    for k, entry in enumerate(history):
        missing = [f for f in HISTORY_FIELDS if not entry.get(f)]
        if missing:
            out.append(f"history entry {k + 1}: no {', '.join(missing)}")
        if k < len(history) - 1 and not entry.get("labels"):
            out.append(f"history entry {k + 1} (set {entry.get('set')}): no labels")
    last, now = history[-1], rules_hash(rules)
    if last.get("hash") != now:
        out.append(f"the rules changed without a history entry: their hash is {now}, the last entry's "
                   f"(set {last.get('set')}) {last.get('hash')}; add an entry saying what changed and why")
    if last.get("set") != rules.get("set"):
        out.append(f"rules.set is {rules.get('set')}, the last history entry's {last.get('set')}")
    return out + code_problems(rules)


def spec_defaults(rules: dict) -> dict:
    """Return the keys every check spec takes from the rules (equivalence band, censoring limit)."""
    return {"equivalence": float(rules.get("equivalence", rcheck.EQUIVALENCE)),
            "censored_max": float(rules.get("censored_max", rcheck.CENSORED_MAX))}


def claim_bands(rules: dict, cid: str) -> dict:
    """Return {number name: relative band} of claim ``cid`` (``rules.bands``: a number or ``{band, ...}``).

    The quantity a band is on is the one the check shows (``show``: percent, reduction or
    ratio), which ``rules.bands`` states beside each band as ``quantity``
    (:func:`quantity_problems` checks that the two agree).
    """
    out = {}
    for name, b in ((rules.get("bands") or {}).get(cid) or {}).items():
        out[name] = float(b.get("band", rules.get("band", rcheck.TOLERANCE)) if isinstance(b, dict) else b)
    return out


#: a quoted number x read as a ratio a / b, per quantity
AS_RATIO = {"percent": lambda x: 1.0 + x / 100.0, "reduction": lambda x: 1.0 - x / 100.0,
            "ratio": lambda x: x}


def quantity_problems(rules: dict, claims: dict, specs_of) -> list[str]:
    """Name every declared band whose ``quantity`` is not the one a check of its number is judged on.

    ``specs_of(cid)``: the claim's check specs.  The number x of ``claims[cid].paper``
    declared on quantity q is judged by a spec whose ``paper`` is x read as q (percent: 1 +
    x / 100; reduction: 1 - x / 100; ratio: x) and whose band is on q (its ``band_on`` or
    ``show``); a declaration no spec fits is a problem.
    """
    out = []
    for cid, numbers in (rules.get("bands") or {}).items():
        specs = [s for s in specs_of(cid) if s.get("kind") in ("ratio_value", "ratio_bound", "no_growth")]
        paper = (claims.get(cid) or {}).get("paper") or {}
        for name, b in numbers.items():
            q = b.get("quantity", "ratio") if isinstance(b, dict) else "ratio"
            if name not in paper:
                out.append(f"rules.bands.{cid}.{name}: the paper quotes no such number")
                continue
            want = AS_RATIO[q](float(paper[name]))
            mine = [s for s in specs if abs(float(s.get("paper", 1.0)) - want) < 1e-9
                    and s.get("band_on", s.get("show", "ratio")) == q]
            if not mine:
                out.append(f"rules.bands.{cid}.{name}: no check judges {paper[name]} on the {q}")
    return out


# --------------------------------------------------------------------------- markdown
def history_lines(doc: dict, results) -> list[str]:
    """Return the section: the rules' hash, every rule set's labels per claim, what changed and why."""
    rules, history = doc.get("rules") or {}, doc.get("history") or []
    sets = [f"set {e.get('set')} ({e.get('commit')})" for e in history]
    lines = ["## The rules and their history", "",
             f"The rules above are `rules` of `config/claims.yaml`, frozen: sha256 of their canonical JSON "
             f"`{rules_hash(rules)}` (`repatt_ros/tools/experiments/reproduction/rules.py`; "
             "`test/tools/test_reproduction_rules.py` fails when they change without a new entry below). "
             "No rule set so far was fixed before the data: each was written after the tables it labels "
             "existed (the column *written* below), so the labels under each are given side by side, "
             "and a label that moves between sets moved with the rules, not the data. The old sets' labels "
             "are their own code run on the committed tables (the main tables are unchanged since set "
             "1).", ""]
    problems = history_problems(doc)
    if problems:
        lines += ["**The history does not tell these rules**: " + "; ".join(problems) + ".", ""]
    now = {r["id"]: r["verdict"] for r in results}
    body = []
    for r in results:
        row = [r["id"], r["title"]]
        for k, e in enumerate(history):
            last = k == len(history) - 1
            row.append(f"**{now[r['id']]}**" if last else (e.get("labels") or {}).get(r["id"], "-"))
        body.append(row)
    lines += md_table(["claim", "statement", *sets], body) + [""]

    def words(e, key):
        return " ".join(str(e.get(key, "")).split())
    body = [[f"set {e.get('set')}", f"`{e.get('commit')}`", f"`{e['hash'][:16]}`" if e.get("hash") else
             "not frozen", words(e, "written"), words(e, "changed"), words(e, "why")] for e in history]
    lines += md_table(["rule set", "commit", "hash", "written", "what changed", "why"], body) + [""]
    return lines


def _band_checks(results, family):
    """[(claim id, Check)] of every check of ``family`` whose outcome depends on a band."""
    out = []
    for r in results:
        if r["id"] not in family:
            continue
        for _, checks in r["parts"]:
            for c in checks:
                kind = c.spec.get("kind")
                if kind not in BAND_KEY or c.outcome == "untested":
                    continue
                if kind in ("faster", "grows") and c.outcome in ("holds", "opposite"):
                    continue            # decided by significance: no band can move it
                out.append((r["id"], c))
    return out


def band_sensitivity(results, tables, bands, family) -> tuple[list, dict]:
    """([(claim id, Check, [outcome at each band])], {claim id: [label at each band]}).

    Every band-dependent check (:func:`_band_checks`) is re-evaluated with its band (its
    ``tolerance`` or ``equivalence``) set to each of ``bands``; a claim's label at a band
    takes the re-evaluated outcomes in place of its checks' own.
    """
    rows, moved = [], {}
    for cid, c in _band_checks(results, family):
        key = BAND_KEY[c.spec["kind"]]
        outs = [evaluate(dict(c.spec, **{key: b}), tables).outcome for b in bands]
        rows.append((cid, c, outs))
        moved[id(c)] = outs
    labels = {}
    for r in results:
        if r["id"] not in family:
            continue
        per = []
        for k in range(len(bands)):
            parts = [part_verdict([moved[id(c)][k] if id(c) in moved else c.outcome for c in checks])
                     for _, checks in r["parts"]]
            per.append(claim_verdict(parts))
        labels[r["id"]] = per
    return rows, labels


def band_sensitivity_lines(results, tables, rules, family) -> list[str]:
    """Return the band-sensitivity section: each band-dependent check, and each claim, at every band."""
    bands = [float(b) for b in rules.get("band_sensitivity") or (0.05, 0.10, 0.15, 0.20)]
    rows, labels = band_sensitivity(results, tables, bands, family)
    heads = [f"±{100 * b:g} %" for b in bands]
    lines = ["## Band sensitivity", "",
             "Every check of C1-C6 whose outcome depends on a band (a value's or a bound's band around the "
             "paper's number, on the quantity the paper quotes; a directional check's equivalence band, "
             "where no significance decides it), re-evaluated at each band; the headline is at the declared "
             "band (`rules.bands`, `rules.equivalence`). Then each claim's label at each band.", ""]
    body = [[cid, c.label, c.band, f"**{c.shown}**", *[outcome_text(o, c.spec) for o in outs]]
            for cid, c, outs in rows]
    lines += md_table(["claim", "check", "declared band", "headline", *heads], body) + [""]
    body = [[r["id"], f"**{r['verdict']}**", *labels[r["id"]]] for r in results if r["id"] in labels]
    lines += md_table(["claim", "headline", *heads], body) + [""]
    return lines
