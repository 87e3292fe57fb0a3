"""Signals of a loop's own (``signals=`` of inner_loop / outer_loop): declared beside the shared
columns, recorded by the engine, written to timeseries.parquet (columns, and what each loop
filled in the file's metadata), to the MCAP topic of the loop (read back with the mcap reader,
every message validated against its schema) and its Foxglove layout; declarations checked at
registration, wrong return lengths one line.

The loops are written here, outside the package, as a user would, and imported from a folder
on sys.path; their values are known functions of the recorded series.
"""

from __future__ import annotations

import json
import sys

import jsonschema
import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader

from wmr_exp.core.controllers import inner_loop, num
from wmr_exp.core.fields import ConfigError

pytestmark = pytest.mark.xdist_group("loop-signals")  # one worker builds its fixtures (conftest.py)

MODULE = "own_signal_loops"
K_P, K_I, K_X, K_Y, K_TH = 8.0, 16.0, 1.0, 4.0, 2.0
LOOPS = f'''
from dataclasses import dataclass
from math import cos, sin

from wmr_exp.core.controllers import inner_loop, num, outer_loop
from wmr_exp.core.model import g_inverse


@dataclass
class PiGains:
    k_p: float = num({K_P}, gt=0.0, unit="1/s")
    k_i: float = num({K_I}, ge=0.0, unit="1/s^2")


@inner_loop("pi_obs", PiGains, state=("int_v",), columns=("d_hat",),
            signals=(("a_v", "m/s^2"), ("e_sq", "m^2")))
def step(p, z, u):
    """PI on v (its integral action k_i int v_e the disturbance estimate d_hat), P on omega."""
    d_hat = p.k_i * z.int_v
    a_v = u.dv_c + p.k_p * u.v_e + d_hat
    tau_1, tau_2 = g_inverse(a_v, u.domega_c + p.k_p * u.omega_e, u.m, u.I, u.b, u.r)
    return tau_1, tau_2, (z.int_v + u.dt * u.v_e,), (d_hat, a_v, u.x_e * u.x_e + u.y_e * u.y_e)


@inner_loop("pi_short", PiGains, signals=(("a_v", "m/s^2"), ("e_sq", "m^2")))
def step_short(p, z, u):
    return p.k_p * u.v_e, p.k_p * u.omega_e, z, (1.0,)


@inner_loop("pi_clash", PiGains, signals=(("cos_the", "1"),))
def step_clash(p, z, u):
    return p.k_p * u.v_e, p.k_p * u.omega_e, z, (1.0,)


@dataclass
class KanayamaGains:
    k_x: float = num({K_X}, gt=0.0, unit="1/s")
    k_y: float = num({K_Y}, gt=0.0, unit="1/m^2")
    k_th: float = num({K_TH}, gt=0.0, unit="1/m")


@outer_loop("kan_sig", KanayamaGains, signals=(("cos_the", "1"),))
def outer_step(p, z, u):
    """Kanayama's law; mu_c' left to sim.mu_c_dot=backward."""
    v_c = u.v_r * cos(u.theta_e) + p.k_x * u.x_e
    w_c = u.omega_r + u.v_r * (p.k_y * u.y_e + p.k_th * sin(u.theta_e))
    return v_c, w_c, 0.0, 0.0, z, (cos(u.theta_e),)


@outer_loop("kan_short", KanayamaGains, signals=(("cos_the", "1"),))
def outer_short(p, z, u):
    return u.v_r, u.omega_r, 0.0, 0.0, z
'''


@pytest.fixture(scope="module")
def conf(tmp_path_factory):
    """The loops' module on sys.path and a Hydra folder of their presets; the search-path override."""
    from wmr_exp.core.controllers import registry

    root = tmp_path_factory.mktemp("own_signals")
    (root / f"{MODULE}.py").write_text(LOOPS)
    for part, names in (("inner", ("pi_obs", "pi_short", "pi_clash")), ("outer", ("kan_sig", "kan_short"))):
        folder = root / "conf" / "controller" / part
        folder.mkdir(parents=True)
        for name in names:
            (folder / f"{name}.yaml").write_text(f"kind: {name}\nmodule: {MODULE}\n")
    sys.path.insert(0, str(root))
    # this worker's later tests see only the loops they would see without this module's (e.g. the
    # factorial sweep, every registered outer loop x every inner loop, has no preset for kan_short)
    with registry.restored():
        yield f"hydra.searchpath=[file://{root / 'conf'}]"
    sys.path.remove(str(root))
    sys.modules.pop(MODULE, None)


@pytest.fixture(scope="module")
def written(conf, tmp_path_factory):
    """One run of kan_sig + pi_obs under a constant disturbance, written (float64 series, MCAP at 50 Hz)."""
    from wmr_exp.experiment.runner import run

    out = tmp_path_factory.mktemp("run") / "run"
    result = run([conf, "controller/outer=kan_sig", "controller/inner=pi_obs", "sim.mu_c_dot=backward",
                  "disturbance=constant", "sim.duration=3", "output.series_dtype=float64",
                  "output.log_rate_hz=50"], output_dir=str(out))
    return out, result


def test_signals_are_columns_with_the_values_the_steps_computed(written):
    out, result = written
    assert result.status == "ok"
    ts = pd.read_parquet(out / "timeseries.parquet")
    assert list(ts.columns[-3:]) == ["cos_the", "a_v", "e_sq"]  # after the columns: outer's, then inner's
    for name in ("cos_the", "a_v", "e_sq", "d_hat"):
        assert np.array_equal(ts[name].to_numpy(), result.sim.series[name]), name
    dt = ts["t"].diff().iloc[1]
    v_e = (ts["v_c"] - ts["v"]).to_numpy()  # no measurement noise: measured = true
    int_v = np.concatenate([[0.0], np.cumsum(dt * v_e[:-1])])
    d_hat = K_I * int_v
    scale = np.abs(ts["a_v"]).max()
    assert np.abs(ts["d_hat"].to_numpy() - d_hat).max() < 1e-12 * max(1.0, np.abs(d_hat).max())
    assert np.abs(ts["a_v"].to_numpy() - (ts["dv_c"].to_numpy() + K_P * v_e + d_hat)).max() < 1e-12 * scale
    assert np.allclose(ts["e_sq"], ts["x_e"] ** 2 + ts["y_e"] ** 2, rtol=1e-12, atol=0)
    assert np.allclose(ts["cos_the"], np.cos(ts["theta_e"]), rtol=1e-12, atol=0)
    # the integral action takes up the constant force: d_hat -> d_1 / m (poles -4, -4: settled by 3 s)
    d_acc = ts["d_1"].to_numpy() / result.run_config.plant.m
    assert d_hat[0] == 0.0 and np.ptp(d_acc) == 0.0 and d_acc[0] > 0.1
    assert abs(d_hat[-1] - d_acc[-1]) < 0.01 * d_acc[-1]
    assert ts["s_1"].isna().all() and (ts["xi_0"] == 0).all()  # loop columns it does not fill


def test_the_run_records_what_each_loop_filled_with_units(written):
    import pyarrow.parquet as pq

    from wmr_exp.experiment.io.run_files import LOOPS_KEY, read_loop_outputs

    out, result = written
    kan = [{"name": "k_x", "unit": "1/s", "allowed": "> 0", "default": K_X},
           {"name": "k_y", "unit": "1/m^2", "allowed": "> 0", "default": K_Y},
           {"name": "k_th", "unit": "1/m", "allowed": "> 0", "default": K_TH}]
    pi = [{"name": "k_p", "unit": "1/s", "allowed": "> 0", "default": K_P},
          {"name": "k_i", "unit": "1/s^2", "allowed": "≥ 0", "default": K_I}]
    expected = {"outer": {"name": "kan_sig", "module": MODULE, "columns": [], "signals": [
                    {"name": "cos_the", "unit": "1"}], "params": kan},
                "inner": {"name": "pi_obs", "module": MODULE, "columns": ["d_hat"], "signals": [
                    {"name": "a_v", "unit": "m/s^2"}, {"name": "e_sq", "unit": "m^2"}], "params": pi}}
    assert result.sim.loops == expected
    assert read_loop_outputs(out / "timeseries.parquet") == expected
    assert json.loads(pq.read_schema(out / "timeseries.parquet").metadata[LOOPS_KEY.encode()]) == expected


def test_read_loop_outputs_refuses_a_record_of_another_shape(tmp_path):
    from wmr_exp.experiment.io.run_files import read_loop_outputs, write_timeseries

    path = tmp_path / "ts.parquet"
    write_timeseries(path, {"t": np.zeros(2)})
    assert read_loop_outputs(path) == {}
    for bad in ({"inner": {"name": "x"}}, {"middle": {}}, {"inner": {"name": "x", "module": "m", "columns": [1],
                                                                      "signals": []}},
                {"inner": {"name": "x", "module": "m", "columns": [], "signals": [], "params": [{"name": "k"}]}}):
        write_timeseries(path, {"t": np.zeros(2)}, loops=bad)
        with pytest.raises(ValueError, match="not a record of the loops"):
            read_loop_outputs(path)


def read_mcap(path):
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        msgs = [(ch.topic, sch, json.loads(m.data)) for sch, ch, m in reader.iter_messages(log_time_order=True)]
        attachments = {a.name: a.data for a in reader.iter_attachments()}
    return summary, msgs, attachments


def test_each_loop_has_a_topic_of_its_own_whose_messages_validate(written):
    out, _ = written
    ts = pd.read_parquet(out / "timeseries.parquet")
    summary, msgs, attachments = read_mcap(out / "run.mcap")
    channels = {ch.topic: summary.schemas[ch.schema_id] for ch in summary.channels.values()}
    assert channels["/loop/inner"].name == "wmr_exp.LoopSignals.pi_obs"
    assert channels["/loop/outer"].name == "wmr_exp.LoopSignals.kan_sig"
    t = ts["t"].to_numpy()
    for topic, fields in (("/loop/inner", {"a_v": "m/s^2", "e_sq": "m^2"}), ("/loop/outer", {"cos_the": "1"})):
        schema = json.loads(channels[topic].data)
        assert channels[topic].encoding == "jsonschema"
        jsonschema.Draft7Validator.check_schema(schema)
        for name, unit in fields.items():
            assert schema["properties"][name]["description"].startswith(f"{name} [{unit}]")
        validator = jsonschema.Draft7Validator(schema)
        got = [m for tp, _s, m in msgs if tp == topic]
        assert len(got) == 151  # 3 s at 50 Hz and the last sample
        for m in got:
            validator.validate(m)
            assert set(m) == {"timestamp", "t", *fields}
        rows = np.searchsorted(t, [m["t"] for m in got])
        for name in fields:
            np.testing.assert_allclose([m[name] for m in got], ts[name].to_numpy()[rows], rtol=1e-9, atol=1e-300)
    layout = json.loads(attachments["foxglove_layout.json"])
    assert layout == json.loads((out / "foxglove_layout.json").read_text())
    paths = [p["value"] for p in layout["configById"]["Plot!wmrloop_inner"]["paths"]]
    assert paths == ["/loop/inner.a_v", "/loop/inner.e_sq"]
    assert "Plot!wmrloop_outer" in json.dumps(layout["layout"])


def test_an_outer_loops_signals_under_the_kinematic_engine(conf):
    from wmr_exp.experiment.runner import run

    r = run([conf, "controller/outer=kan_sig", "controller/inner=ideal", "sim.duration=2"])
    assert r.status == "ok" and list(r.timeseries.columns[-1:]) == ["cos_the"]
    assert np.allclose(r.timeseries["cos_the"], np.cos(r.timeseries["theta_e"]), rtol=1e-12, atol=0)
    assert r.sim.loops["inner"] == {"name": "ideal", "module": "wmr_exp.core.controllers.ideal", "columns": [],
                                    "signals": [], "params": []}


def test_two_loops_declaring_one_signal_name_is_a_config_error(conf):
    from wmr_exp.experiment.compose import compose_plain
    from wmr_exp.experiment.config import validate

    cfg = compose_plain([conf, "controller/outer=kan_sig", "controller/inner=pi_clash"])
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    assert str(err.value) == ("config error: controller = 'kan_sig+pi_clash': the outer loop 'kan_sig' and the "
                              "inner loop 'pi_clash' both declare the signal 'cos_the'; a run's signals need "
                              "distinct names")


@pytest.mark.parametrize("outer, inner, reason", [
    ("paper", "pi_short", "controller.inner = 'pi_short': Numba cannot compile own_signal_loops.step_short: it "
                          "returns (float64, float64, (), (float64,)): a record of 1 value, where the loop declares "
                          "0 columns (none) and 2 signals (a_v, e_sq): 2 values, the columns first"),
    ("kan_short", "pi_obs", "controller.outer = 'kan_short': Numba cannot compile own_signal_loops.outer_short: it "
                            "returns (float64, float64, float64, float64, ()): 5 values, where an outer loop "
                            "declaring signals returns 6: (v_c, omega_c, v_c', omega_c', z_next, (one value per "
                            "declared signal))"),
])
def test_a_wrong_number_of_signal_values_is_one_line(conf, capsys, outer, inner, reason):
    from wmr_exp.cli import prevalidate

    code, _ = prevalidate([conf, f"controller/outer={outer}", f"controller/inner={inner}", "sim.duration=0.01"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and lines == [f"wmr_exp: config error: {reason}"]


def _step(p, z, u):
    return 0.0, 0.0, z, ()


@pytest.mark.parametrize("signals, message", [
    ("a_v", "signals = 'a_v': must be a tuple of (name, unit) pairs"),
    (("a_v", "m"), "signals: 'a_v' is not a (name, unit) pair"),
    ((("a v", "m"),), "name 'a v' must be an identifier"),
    ((("_a", "m"),), "name '_a' must be an identifier"),
    ((("a" * 41, "m"),), "must be an identifier of letters, digits and _ (a letter first, at most 40"),
    ((("d_hat", "m/s^2"),), "name 'd_hat' is a column of the series; a signal needs a name of its own "
                            "(declare a shared column with columns=)"),
    ((("theta", "rad"),), "name 'theta' is a column of the series"),
    ((("timestamp", "s"),), "name 'timestamp' is reserved"),
    ((("a_v", 1.0),), "unit 1.0 of 'a_v' must be a string of 1 to 40 printable characters"),
    ((("a_v", ""),), "unit '' of 'a_v' must be a string"),
    ((("a_v", "m\n"),), "unit 'm\\n' of 'a_v' must be a string"),
    ((("a_v", "m"), ("a_v", "s")), "'a_v' is declared twice"),
    (tuple((f"g_{i}", "1") for i in range(33)), "33 declared, at most 32 allowed"),
])
def test_a_bad_signal_declaration_is_refused_at_registration(signals, message):
    from dataclasses import dataclass

    @dataclass
    class Gains:
        k: float = num(1.0)

    with pytest.raises(ValueError) as err:
        inner_loop("never_registered", Gains, signals=signals)(_step)
    assert str(err.value).startswith("inner loop 'never_registered': signals")
    assert message in str(err.value), str(err.value)




def test_the_report_draws_a_loops_d_hat_and_its_own_signals(written):
    """The per-scenario figures of a run whose loops declare d_hat and signals of their own, beside
    one without the loops' record (a series written before it: its d_hat is NaN, so not drawn)."""
    from wmr_exp.report import figures as F
    from wmr_exp.report.load import read_series_and_loops
    from wmr_exp.report.scenario_figs import Look, Run, scenario_figures

    out, result = written
    series, loops = read_series_and_loops(out.parent, out.name)
    assert loops == result.sim.loops and {"cos_the", "a_v", "e_sq"} <= set(series)
    bare = series[[c for c in series if c not in ("cos_the", "a_v", "e_sq")]].assign(d_hat=np.nan)
    runs = [Run("pi_obs", 0, series, loops=loops), Run("bare", 0, bare)]
    look = Look({"pi_obs": F.PALETTE[0], "bare": F.PALETTE[1]}, {"pi_obs": "solid", "bare": (0, (5, 2))},
                {"pi_obs": None, "bare": None})
    with F.style():
        figs = {f.key.removeprefix("sc-"): f for f in scenario_figures("const", runs, look, "sc", "seed 0")}
    assert "xi" not in figs  # neither loop has adaptive estimates
    dhat = figs["dhat"]
    assert dhat.caption.endswith("No d̂ (its loop has none): bare.")
    (ax,) = dhat.axes
    assert ax["series"] == ["pi_obs"] and ax["ylabel"] == F.label("d_hat")
    d = series["d_hat"].to_numpy()
    assert d.min() <= ax["ydata"][0] <= d.min() + 0.01 * np.ptp(d)
    assert d.max() - 0.01 * np.ptp(d) <= ax["ydata"][1] <= d.max()
    own = figs["own"]
    assert own.title == "Loops' own signals"
    assert "in their declared units: cos_the (kan_sig); a_v (pi_obs); e_sq (pi_obs)." in own.caption
    assert [a["ylabel"] for a in own.axes] == ["cos_the (1)", "a_v (m/s^2)", "e_sq (m^2)"]
    for a, name in zip(own.axes, ("cos_the", "a_v", "e_sq")):
        y = series[name].to_numpy()
        assert a["series"] == ["pi_obs"]
        assert y.min() <= a["ydata"][0] <= y.min() + 0.01 * np.ptp(y)
        assert y.max() - 0.01 * np.ptp(y) <= a["ydata"][1] <= y.max()


def test_the_gains_table_gives_each_gain_its_unit_range_and_source(written):
    """The report's table of gains from the loops' record of a run: the dataclass's unit and allowed
    values; the source by precedence (swept, tuned, command line, default, preset file); kind and
    module are not gains."""
    from wmr_exp.report.load import Sweep
    from wmr_exp.report.setup_tables import controller_table, loop_records

    out, result = written
    df = pd.DataFrame({"run_dir": [out.name], "controller_label": ["mine"], "scenario": ["s"], "status": ["ok"]})
    keys = ["controller.inner.k_i", "controller.outer.k_y"]
    sweep = Sweep(out.parent, "t", df, keys, [], {"controller.outer.k_y": str(K_Y)}, ["mine"], ["s"], [0])
    records = loop_records(sweep)
    assert records == {"mine": result.sim.loops}
    cfg = {"controller": {"outer": {"kind": "kan_sig", "module": MODULE, "k_x": 3.0, "k_y": K_Y, "k_th": K_TH},
                          "inner": {"kind": "pi_obs", "module": MODULE, "k_p": K_P, "k_i": K_I}}}
    tuned = {"mine": {("outer", "k_th"): "tuned: best of 6 trials in [0.5, 8], tuning section"}}
    (row,) = controller_table(sweep, {"mine": cfg}, per_controller=tuned, records=records)
    outer, inner = row["loops"]
    assert outer["name"] == f"kan_sig ({MODULE})" and inner["name"] == f"pi_obs ({MODULE})"
    assert [(p["text"], p["allowed"], p["source"]) for p in outer["params"]] == [
        ("k_x (K_x) = 3 1/s", "> 0", "its preset file"),                     # not the dataclass's 1.0
        ("k_y (K_y) = 4 1/m^2", "> 0", "command line (controller.outer.k_y=4.0)"),
        ("k_th = 2 1/m", "> 0", "tuned: best of 6 trials in [0.5, 8], tuning section")]
    assert [(p["text"], p["allowed"], p["source"]) for p in inner["params"]] == [
        ("k_p (K_p) = 8 1/s", "> 0", f"the default in {MODULE}"),
        ("k_i = 16 1/s^2", "≥ 0", "swept (controller.inner.k_i)")]
