"""The collocated copies of the paper's contact scenarios (scenarios/paper/collocated/) and the
tuning studies (scenarios/tuning/) stay in step with the paper scenarios they are made from:
the copies differ from them in the servo's wiring only, and each study's parameters, flow cases
and metrics are those of the scenario it tunes."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

from cosim.scenario import load_scenario, resolve
from cosim.studies.spec import load_campaign, load_tune

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper"
COLLOCATED = PAPER / "collocated"
TUNING = ROOT / "scenarios" / "tuning"


def _derive():
    spec = importlib.util.spec_from_file_location("collocated_derive", COLLOCATED / "derive.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", _derive().NAMES)
def test_collocated_copies_are_the_paper_files_with_the_motor_encoders(name):
    derive = _derive()
    paper = (PAPER / f"{name}.yaml").read_text()
    copy = (COLLOCATED / f"{name}.yaml").read_text()
    assert copy == derive.derive(name, paper), \
        f"run python scenarios/paper/collocated/derive.py ({name}.yaml is out of date)"
    p, c = load_scenario(PAPER / f"{name}.yaml"), load_scenario(COLLOCATED / f"{name}.yaml")
    wiring = lambda s: {(x.src, x.src_var, x.dst, x.dst_var) for x in s.connections}  # noqa: E731
    assert wiring(p) - wiring(c) == {("plant", "q", "pos", "q"), ("plant", "qd", "pos", "qd")}
    assert wiring(c) - wiring(p) == {("plant", "q_motor", "pos", "q"),
                                     ("plant", "qd_motor", "pos", "qd")}
    assert c.variants == p.variants and c.metrics == p.metrics and c.stop_time == p.stop_time


def _metric_names(*expressions):
    words = {w for e in expressions if e for w in re.findall(r"[A-Za-z_][A-Za-z_0-9]*", e)}
    return words - {"and", "or", "not", "abs", "min", "max"}


@pytest.mark.parametrize("study", sorted(p.name for p in TUNING.glob("*.tune.yaml")))
def test_tuning_studies_match_their_scenario(study, built_fmus):
    spec = load_tune(TUNING / study)
    metrics = load_scenario(spec.scenario).metrics
    assert _metric_names(spec.objective, spec.passes, *spec.constraints) <= set(metrics)
    # every tuned variable exists (resolving refuses an unknown one) and takes its range
    lows = [f"{t}={p.low}" for p in spec.params if p.choices is None for t in p.targets]
    resolve(load_scenario(spec.scenario, spec.variant, sets=lows), build=False)
    # each case is the flow of the paper variant of its name; a case of another scenario
    # (the path beside the point) the flow of the variant it names
    for case, sets in spec.cases.items():
        own = spec.case_specs.get(case)
        scenario = own.scenario if own is not None and own.scenario else spec.scenario
        # (a case on another pipe, "pvc6_flow0.0", is the flow of "proposed_flow0.0")
        flow_case = case.rsplit("_", 1)[-1] if "_flow" in case else case
        paper_variant = own.variant if own is not None and own.variant else \
            f"proposed_{flow_case}"
        assert paper_variant in load_scenario(scenario).variants, (study, case)
        base = spec.variant if scenario == spec.scenario else paper_variant
        tuned = resolve(load_scenario(scenario, base, sets=sets), build=False)
        paper = resolve(load_scenario(scenario, paper_variant), build=False)
        assert tuned.values["flow"] == paper.values["flow"], (study, case)
        if own is not None:
            case_metrics = load_scenario(scenario).metrics
            names = _metric_names(own.objective, own.passes, *(own.constraints or []))
            assert names <= set(case_metrics), (study, case)


@pytest.mark.parametrize("study", sorted(p.name for p in TUNING.glob("montecarlo*.yaml")))
def test_campaigns_match_their_scenario(study, built_fmus):
    spec = load_campaign(TUNING / study)
    metrics = load_scenario(spec.scenario).metrics
    assert _metric_names(spec.passes) <= set(metrics)
    for group, sets in spec.groups.items():
        resolve(load_scenario(spec.scenario, spec.variant, sets=spec.sets + sets), build=False)
    # the paper's printed gains are those of the scenario's paper_gains variant
    printed = resolve(load_scenario(spec.scenario, spec.variant,
                                    sets=spec.groups["paper_printed"]), build=False)
    paper = resolve(load_scenario(spec.scenario, "paper_gains_proposed_flow0.0"), build=False)
    for comp in ("adm", "pos"):
        assert printed.values[comp] == paper.values[comp], (study, comp)


#: campaigns that switch one cause and keep montecarlo.yaml's draws, and the varied parameter
#: each one fixes instead (its group sets give the cause; docs/paper/contact.md quotes them)
CAUSE_CAMPAIGNS = {"lift_montecarlo.yaml": None, "pvc6_causes.yaml": "plant.pipe_material"}


@pytest.mark.parametrize("study", sorted(CAUSE_CAMPAIGNS))
def test_cause_campaigns_draw_the_campaign_s_model_errors(study, built_fmus):
    """A cause campaign is montecarlo.yaml with one thing changed: the same distributions,
    samples, sampler, seed, pass rule and shipped gains (no group sets adm or pos), so that its
    rates compare with the campaign's."""
    spec, base = load_campaign(TUNING / study), load_campaign(TUNING / "montecarlo.yaml")
    fixed = CAUSE_CAMPAIGNS[study]
    assert spec.vary == [v for v in base.vary if v[0] != fixed]
    assert (spec.samples, spec.sampler, spec.seed, spec.grid, spec.passes, spec.stop) == \
        (base.samples, base.sampler, base.seed, base.grid, base.passes, base.stop)
    assert fixed is None or any(s.startswith(f"{fixed}=") for s in spec.sets)
    for group, sets in spec.groups.items():
        assert not any(s.startswith(("adm.", "pos.")) for s in sets), (study, group)
        resolve(load_scenario(spec.scenario, spec.variant, sets=spec.sets + sets), build=False)


#: friction_montecarlo.yaml's hypotheses of the joints' dry friction, as --set lists
FRICTION_HYPOTHESES = {
    "modelled": [], "no_motor": ["plant.realism_motor_friction=false"],
    "no_output": ["plant.friction_coulomb=0.0", "plant.friction_breakaway=0.0"],
    "none": ["plant.realism_motor_friction=false", "plant.friction_coulomb=0.0",
             "plant.friction_breakaway=0.0"]}


def test_the_friction_campaign_crosses_each_gain_set_with_each_friction(built_fmus):
    """friction_montecarlo.yaml: montecarlo.yaml's draws, and every gain set under every
    friction hypothesis: a group differs from its gains' "modelled" group by the friction's
    sets only, and the tuned gain sets are their studies' kept best."""
    import yaml

    spec, base = load_campaign(TUNING / "friction_montecarlo.yaml"), \
        load_campaign(TUNING / "montecarlo.yaml")
    assert (spec.vary, spec.samples, spec.sampler, spec.seed, spec.grid, spec.passes,
            spec.stop, spec.sets) == (base.vary, base.samples, base.sampler, base.seed,
                                      base.grid, base.passes, base.stop, base.sets)
    kept = {"shipped": None, "friction24": "best_friction", "filter52": "best_filter",
            "inner": "best_inner", "usde": "best_usde"}
    #: what a gain set changes beside its kept files: the inner loop's law
    law = {"usde": ["pos.control_law=ctc_usde"]}
    assert set(spec.groups) == {f"{g}_{h}" for g in kept for h in FRICTION_HYPOTHESES}
    for gains, folder in kept.items():
        files = sorted((TUNING / folder).glob("*.yaml")) if folder else []
        tuned = [f"{f.stem}.{k}" for f in files for k in yaml.safe_load(f.read_text())]
        modelled = [s for s in spec.groups[f"{gains}_modelled"] if s not in law.get(gains, [])]
        assert sorted(s.split("=")[0] for s in modelled) == sorted(tuned), gains
        for hypothesis, friction in FRICTION_HYPOTHESES.items():
            sets = spec.groups[f"{gains}_{hypothesis}"]
            assert sorted(sets) == sorted(modelled + law.get(gains, []) + friction), \
                (gains, hypothesis)
            resolve(load_scenario(spec.scenario, spec.variant, sets=spec.sets + sets),
                    build=False)


#: the paper's printed gains (Sec. V-C: T1, T2, k; Sec. V-D: Md, Bd, Kd, Kp, Kv), in SI
PRINTED = {("adm", "Md[3]"): 10.0, ("adm", "Bd[3]"): 400.0, ("adm", "Kd[3]"): 1000.0,
           ("adm", "Md[4]"): 1.0, ("adm", "Bd[4]"): 40.0, ("adm", "Kd[4]"): 100.0,
           ("adm", "Kp"): 120.0, ("adm", "Kv"): 10.0,
           ("pos", "T1[1]"): 2.0, ("pos", "T1[4]"): 1.0, ("pos", "T2[1]"): 6.0,
           ("pos", "T2[4]"): 2.0, ("pos", "k"): 0.05}


@pytest.mark.parametrize("name", ["point_inspection", "path_inspection"])
def test_the_paper_gains_variants_run_the_printed_gains(name, built_fmus):
    """Every paper_gains_* variant sets each printed gain itself: one it leaves out runs with
    the tuned value of the scenario (Kp and Kv once did)."""
    scenario = load_scenario(PAPER / f"{name}.yaml")
    variants = [v for v in scenario.variants if v.startswith("paper_gains_")]
    assert variants
    for v in variants:
        values = resolve(load_scenario(PAPER / f"{name}.yaml", v), build=False).values
        got = {k: float(values[k[0]][k[1]]) for k in PRINTED}
        assert got == PRINTED, (name, v)
