"""Campaign sweeps: variants (setups compared on paired samples), discrete noise levels, tag
dropout, frame rate and target size; their columns, summaries and the spec's errors."""

import csv

import numpy as np
import pytest

from nfvs_drake.campaigns import LocalEngine, run_campaign
from nfvs_drake.campaigns.sampling import draw_sample
from nfvs_drake.campaigns.spec import CampaignSpec, CampaignVariant, InitialPoseDistribution, PerturbationConfig
from nfvs_drake.campaigns.spec_io import CampaignSpecError, base_scenario, check_spec
from nfvs_drake.scenarios import load_scenario

OVERLAY = ("gains: {k2: 4.0e-05}\nspeed_limits: {planner_v_max_mps: 0.15, planner_omega_max_radps: 0.4, "
           "z1_star_max_m: 0.6, twist_v_max_mps: 0.3, twist_omega_max_radps: 0.8}\n")


def _spec(**kw):
    spec = CampaignSpec(name="sweep", scenario="task4", overlay=OVERLAY, controllers=["nf"], samples=8, seed=3,
                        duration_s=6.0, initial_pose=InitialPoseDistribution(rotation_deg=[0.0, 40.0]),
                        perturbations=PerturbationConfig(pixel_noise_levels_px=[0.0, 0.5]),
                        variants=[CampaignVariant(name="points"),
                                  CampaignVariant(name="board", overlay="target: {kind: apriltag_board}")])
    for k, v in kw.items():
        setattr(spec, k, v)
    return check_spec(spec)


def test_cells_share_their_draws_and_get_their_variant_and_level():
    spec = _spec()
    bases = {v.name: base_scenario(spec, v) for v in spec.variants}
    samples = [draw_sample(spec, bases[spec.variant_of(i).name], i) for i in range(8)]
    p = [s.parameters for s in samples]
    assert [x.variant for x in p[:4]] == ["points", "board", "points", "board"]
    assert [x.pixel_noise_px for x in p[:4]] == [0.0, 0.0, 0.5, 0.5]
    assert len({x.rotation_deg for x in p[:4]}) == 1 and p[4].rotation_deg != p[0].rotation_deg  # paired cells
    scenarios = [load_scenario(s.scenario_yaml) for s in samples[:2]]
    assert scenarios[0].target.kind == "points" and scenarios[1].target.kind == "apriltag_board"
    assert scenarios[0].camera.noise_seed == scenarios[1].camera.noise_seed


def test_dropout_frame_rate_and_target_scale_are_drawn_and_applied():
    spec = _spec(variants=[CampaignVariant(name="board", overlay="target: {kind: apriltag_board}")],
                 perturbations=PerturbationConfig(tag_dropout=[0.05, 0.2], frame_rate_hz=[15.0, 60.0],
                                                  target_scale=[0.8, 1.2]))
    base = base_scenario(spec, spec.variants[0])
    sample = draw_sample(spec, base, 0)
    s = load_scenario(sample.scenario_yaml)
    q = sample.parameters
    assert 0.05 <= q.tag_dropout <= 0.2 and s.camera.tag_dropout == q.tag_dropout
    assert 15 <= q.frame_rate_hz <= 60 and s.camera.frame_rate_hz == q.frame_rate_hz
    assert s.target.board.tag_size_m == pytest.approx(0.0352 * q.target_scale)
    np.testing.assert_allclose(np.abs(s.target.points)[:, :2], 0.04 * q.target_scale)


def test_a_sweep_campaign_writes_its_columns_summaries_and_figure(tmp_path):
    spec = _spec()
    out = run_campaign(spec, tmp_path, LocalEngine(1), progress=False)
    assert out.complete and len(out.summaries) == 4
    assert {(s["variant"], s["pixel_noise_px"]) for s in out.summaries} == {
        ("points", 0.0), ("points", 0.5), ("board", 0.0), ("board", 0.5)}
    rows = list(csv.DictReader(open(tmp_path / "results.csv")))
    assert {r["variant"] for r in rows} == {"points", "board"} and "tag_dropout" in rows[0]
    assert (tmp_path / "success_vs_noise_level.png").stat().st_size > 10_000
    assert "board σ=0.5 nf" in (tmp_path / "summary.md").read_text()


@pytest.mark.parametrize(("change", "words"), [
    (dict(perturbations=PerturbationConfig(pixel_noise_px=[0.1, 0.2], pixel_noise_levels_px=[0.5])), "exclusive"),
    (dict(variants=[CampaignVariant(name="a"), CampaignVariant(name="a")]), "distinct names"),
    (dict(perturbations=PerturbationConfig(tag_dropout=[0.0, 1.5])), "perturbations.tag_dropout"),
    (dict(perturbations=PerturbationConfig(frame_rate_hz=[30.0])), "perturbations.frame_rate_hz"),
    (dict(initial_pose=InitialPoseDistribution(max_view_angle_deg=120.0)), "max_view_angle_deg"),
])
def test_bad_sweep_specs_name_the_field(change, words):
    with pytest.raises(CampaignSpecError, match=words):
        _spec(**change)
