"""Bad specs are refused before anything runs: exit 2, the file and key named, nothing written."""

import pytest

from pipeline.cli import main

HEAD = '[study]\nname = "bad"\nseed = 1\nreplicates = 2\n'

BAD = [
    # (spec text, the key the message must name, a word of what is allowed)
    (HEAD + "[vehicle]\nmas_kg = 2000.0\n", "vehicle.mas_kg", "mass_kg"),
    (HEAD + "[controler]\nkind = 'linear'\n", "controler", "controller"),
    (HEAD + "[vehicle]\nmass_kg = 'heavy'\n", "vehicle.mass_kg", "number"),
    (HEAD + "[vehicle]\nmass_kg = -5.0\n", "vehicle.mass_kg", "> 0"),
    (HEAD + "[plant]\ninertia_scale = [1.0, 0.0, 1.0]\n", "plant.inertia_scale", "> 0"),
    (HEAD + "[vehicle]\nthrust_min_n = 3200.0\n", "vehicle.thrust_min_n", "thrust_max_n"),
    (HEAD + "[vehicle]\nmass_kg = nan\n", "vehicle.mass_kg", "nan"),
    (HEAD + "[dispersions]\nmass_scale = { dist = 'normal', mean = 1.0, std = -0.1 }\n",
     "dispersions.mass_scale.std", "> 0"),
    (HEAD + "[dispersions]\nmass_scale = { dist = 'uniform', low = 1.2, high = 0.8 }\n",
     "dispersions.mass_scale.low", "below high"),
    (HEAD + "[simulation]\nattitude_hz = 7\n", "simulation.attitude_hz", "divide"),
    (HEAD + "[simulation]\nposition_hz = 3\n", "simulation.position_hz", "divide"),
    (HEAD + "[controller]\nkind = 'pid'\n", "controller.kind", "weighted_geometric"),
    (HEAD + "[sweep]\ncontroller = ['linear', 'lqr']\n", "sweep.controller", "weighted_geometric"),
    (HEAD + "[sweep]\nkp_xyz = [0.1, 0.2]\n", "sweep.kp_xyz", "kp_xy"),
    (HEAD + "[sweep]\nkp_xy = []\n", "sweep.kp_xy", "empty"),
    ('[study]\nname = "bad"\nreplicates = 0\n', "study.replicates", ">= 1"),
    ('[study]\nname = "../escape"\nreplicates = 1\n', "study.name", "folder name"),
    ('[study]\nname = "x/y"\nreplicates = 1\n', "study.name", "folder name"),
    (HEAD + "[dispersions]\nmass_scale = { dist = 'gamma', shape = 2.0 }\n", "dispersions.mass_scale.dist",
     "truncnorm"),
    (HEAD + "[dispersions]\nmass_scale = { dist = 'uniform', low = -0.5, high = 1.0 }\n",
     "dispersions.mass_scale", "truncnorm"),
    (HEAD + "[sweep]\nmass_scale = [1.0, 1.1]\n[dispersions]\nmass_scale = { dist = 'uniform', low = 0.9, high = 1.1 }\n",
     "dispersions.mass_scale", "in one place only"),
    (HEAD + "[sweep]\nsnr_db = [80.0, -inf]\n", "sweep.snr_db", "dB"),
    (HEAD + "[requirements]\nmse_q_max = 1.0\n", "requirements.mse_q_max", "did you mean 'mse_z_max'"),
    (HEAD + "[simulation]\ndynamics_hz = 5000.5\n", "simulation.dynamics_hz", "whole number"),
    (HEAD + "[sweep]\nkp_xy = [0.1, 0.1]\n", "sweep.kp_xy", "twice"),
    (HEAD + "[traces]\nreplicates = 1\nhz = 3\n", "traces.hz", "divide"),
    (HEAD + "[plant]\ninertia_scale = [0.7, 0.7, 1.3]\n", "plant.inertia_scale", "triangle"),
    (HEAD + "this is = not toml [\n", None, "not valid TOML"),
    # a parameter in two places is ambiguous (snr_db sets both SNRs)
    (HEAD + "[noise]\nsnr_db = 80.0\n[sweep]\nsnr_db = [inf, 40.0]\n", "sweep.snr_db", "one place only"),
    (HEAD + "[noise]\nsensor_snr_db = 60.0\n[sweep]\nsnr_db = [inf, 40.0]\n", "sweep.snr_db", "sensor_snr_db"),
    (HEAD + "[noise]\nsnr_db = 80.0\nthruster_snr_db = 60.0\n", "noise.thruster_snr_db", "noise.snr_db"),
    (HEAD + "[sweep]\nsnr_db = [inf, 40.0]\nsensor_snr_db = [90.0, 80.0]\n", "sweep.sensor_snr_db", "sweep.snr_db"),
    (HEAD + "[controller]\nkind = 'linear'\n[sweep]\ncontroller = ['linear', 'geometric']\n", "sweep.controller",
     "controller.kind"),
    (HEAD + "[plant]\nmass_scale = 1.1\n[dispersions]\nmass_scale = { dist = 'uniform', low = 0.9, high = 1.1 }\n",
     "dispersions.mass_scale", "plant.mass_scale"),
    (HEAD + "[noise]\nsnr_db = 60.0\n[dispersions]\nsensor_snr_db = { dist = 'uniform', low = 30.0, high = 90.0 }\n",
     "dispersions.sensor_snr_db", "noise.snr_db"),
    (HEAD + "[sweep]\ninertia_scale = [1.0, [1.0, 1.0, 1.0]]\n", "sweep", "same run parameters"),
    ("[study]\nname = 'bad'\nreplicates = 1\n[vehicle]\nmass_kg = 2000.0\nmass_kg = 2100.0\n", None, "not valid TOML"),
    # the campaign's parameters (issue #21)
    (HEAD + "[plant]\nengine_out = 8\n", "plant.engine_out", "0..7"),
    (HEAD + "[plant]\nengine_out = -2\n", "plant.engine_out", "-1 for none"),
    (HEAD + "[sweep]\nengine_out = [-1, 3, 8]\n", "sweep.engine_out", "0..7"),
    (HEAD + "[plant]\nengine_out = 2.5\n", "plant.engine_out", "whole number"),
    (HEAD + "[plant]\nactuator_delay_s = -0.01\n", "plant.actuator_delay_s", ">= 0"),
    (HEAD + "[plant]\nactuator_tau_s = -1\n", "plant.actuator_tau_s", ">= 0"),
    (HEAD + "[sweep]\nactuator_tau_s = [0.0, -0.02]\n", "sweep.actuator_tau_s", ">= 0"),
    (HEAD + "[noise]\nsensor_latency_s = -0.02\n", "noise.sensor_latency_s", ">= 0"),
    (HEAD + "[plant]\nengine_out_s = -1.0\n", "plant.engine_out_s", ">= 0"),
    (HEAD + "[plant]\nmisalignment_deg = " + str([[0.1, 0.2]] * 7) + "\n", "plant.misalignment_deg", "8 rows of 2"),
    (HEAD + "[plant]\nmisalignment_deg = " + str([[0.1, 0.2, 0.0]] * 8) + "\n", "plant.misalignment_deg",
     "8 rows of 2"),
    (HEAD + "[plant]\nmisalignment_deg = 95.0\n", "plant.misalignment_deg", "below 90"),
    (HEAD + "[environment]\nair_density_kg_m3 = -1\n", "environment.air_density_kg_m3", ">= 0"),
    (HEAD + "[environment]\ngust_tau_s = 0.0\n", "environment.gust_tau_s", "> 0"),
    (HEAD + "[environment]\ndrag_area_m2 = 5.0\n", "environment.drag_area_m2", "moving air"),
    (HEAD + "[plant]\nthrust_scale = [1.0, 1.0, 1.0]\n", "plant.thrust_scale", "list of 8"),
    (HEAD + "[plant]\nthrust_scale = -0.5\n", "plant.thrust_scale", ">= 0"),
    (HEAD + "[plant]\ncg_offset_m = [0.01, 0.0]\n", "plant.cg_offset_m", "list of 3"),
    (HEAD + "[environment]\nwind_m_s = 'strong'\n", "environment.wind_m_s", "number"),
    (HEAD + "[plant]\nfuel_depletion = 1\n", "plant.fuel_depletion", "true or false"),
    (HEAD + "[controller]\nallocation = 'smart'\n", "controller.allocation", "aware"),
    (HEAD + "[dispersions]\nthrust_scale = { dist = 'normal', mean = 1.0, std = 0.2 }\n", "dispersions.thrust_scale",
     "truncnorm"),
    (HEAD + "[dispersions]\nactuator_delay_s = { dist = 'uniform', low = -0.01, high = 0.05 }\n",
     "dispersions.actuator_delay_s", ">= 0"),
    (HEAD + "[dispersions]\nengine_out = { dist = 'uniform', low = 0.0, high = 7.0 }\n", "dispersions.engine_out",
     "real-valued"),
    (HEAD + "[dispersions]\nfuel_depletion = { dist = 'uniform', low = 0.0, high = 1.0 }\n",
     "dispersions.fuel_depletion", "real-valued"),
    (HEAD + "[dispersions]\nthrust_scale = { dist = 'uniform', low = 0.9, high = 1.1, per_axis = false }\n",
     "dispersions.thrust_scale.per_axis", "apart"),
    (HEAD + "[dispersions]\nmass_scale = { dist = 'uniform', low = 0.9, high = 1.1, per_axis = true }\n",
     "dispersions.mass_scale.per_axis", "vector"),
    (HEAD + "[dispersions]\nthrust_scale = { dist = 'uniform', low = 0.9, high = 1.1 }\n"
     "cg_offset_m = { dist = 'uniform', low = -0.02, high = 0.02 }\n"
     "[[correlation]]\nparams = ['thrust_scale', 'cg_offset_m']\nrho = 0.5\n",
     "correlation[0].params", "same elements"),
]


@pytest.mark.parametrize("text,key,allowed", BAD, ids=[b[1] or "toml" for b in BAD])
def test_bad_spec_exits_2_naming_file_and_key_and_writes_nothing(tmp_path, monkeypatch, capsys,
                                                                 text, key, allowed):
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    code = main(["run", str(spec)])
    err = capsys.readouterr().err
    assert code == 2
    assert str(spec) in err
    if key:
        assert key in err
    assert allowed in err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no data/ folder, nothing


def test_a_spec_saved_with_a_byte_order_mark_is_read(tmp_path, capsys):
    spec = tmp_path / "bom.toml"
    spec.write_bytes(b"\xef\xbb\xbf" + (HEAD + "[simulation]\nduration_s = 0.5\n").encode())
    assert main(["expand", str(spec)]) == 0
    assert "bad: 1 cases x 2 replicates, 1 of them run once = 1 runs" in capsys.readouterr().out
    latin = tmp_path / "latin.toml"
    latin.write_bytes((HEAD + "description = 'caf\xe9'\n").encode("latin-1"))
    assert main(["expand", str(latin)]) == 2
    assert "not UTF-8" in capsys.readouterr().err


def test_a_missing_spec_file_is_a_usage_error(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_bad_command_line_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["run", "x.toml", "--jobs", "0"])
    assert exc.value.code == 2
