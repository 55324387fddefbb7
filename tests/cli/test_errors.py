"""Bad specs and bad paths: exit status 2, ONE line on stderr that names the file, the key
and what was expected, and nothing written."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import pytest
from helpers import CHAIN, FLEX, SMALL, run_cli


def edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


# (name, spec text, expected fragment of the single error line after "SPEC.toml: ")
CASES = [
    ("unknown_key", edit(SMALL, 'preset = "acrobot.seed"', 'preset = "acrobot.seed"\nmass1 = 3'),
     "key 'model.mass1': unknown key"),
    ("unknown_key_hint", edit(SMALL, "steps = 500", "steps = 500\nrecord_evry = 5"),
     "key 'simulation.record_evry': unknown key (did you mean 'record_every'?)"),
    ("unknown_section", SMALL + "\n[plotting]\nx = 1\n", "key 'plotting': unknown key"),
    ("wrong_type", edit(SMALL, "dt = 0.002", 'dt = "fast"'),
     "key 'simulation.dt': expected a number > 0, got \"fast\" (a string)"),
    ("wrong_type_int", edit(SMALL, "steps = 500", "steps = 500.5"),
     "key 'simulation.steps': expected an integer >= 1, got 500.5"),
    ("missing_model", edit(SMALL, '[model]\npreset = "acrobot.seed"\n', ""),
     "key 'model': missing required section [model]"),
    ("negative_dt", edit(SMALL, "dt = 0.002", "dt = -0.002"),
     "key 'simulation.dt': expected a number > 0, got -0.002"),
    ("out_of_range", edit(SMALL, 'preset = "acrobot.seed"', 'preset = "acrobot.seed"\nm1 = -1'),
     "key 'model.m1': expected a number > 0, got -1"),
    ("missing_key", edit(SMALL, "n = 8\n", ""), "key 'initial.n': missing required key"),
    ("wrong_length", edit(SMALL, "[0.05, 0.05, 0.1, 0.1]", "[0.05, 0.05, 0.1]"),
     "key 'initial.half_width': expected a list of 4 numbers, got 3"),
    ("key_of_other_kind", edit(SMALL, "seed = 3", "seed = 3\nstd = [1, 1, 1, 1]"),
     "key 'initial.std': not accepted with kind = \"uniform\""),
    ("unknown_preset", edit(SMALL, '"acrobot.seed"', '"acrobot.seeds"'),
     "key 'model.preset': expected one of \"acrobot.seed\""),
    ("unknown_controller", edit(SMALL, '"state_feedback"', '"no_pid"'),
     "key 'controller.kind': expected one of \"zero\", \"open_loop\", \"state_feedback\""),
    ("bad_equilibrium", edit(SMALL, 'equilibrium = "upright"', 'equilibrium = [1, 0, 0, 0]'),
     "key 'controller.equilibrium': the LQR point is not an equilibrium"),
    ("both_steps_and_duration", edit(SMALL, "steps = 500", "steps = 500\nduration = 1.0"),
     "key 'simulation': give exactly one of 'steps' or 'duration'"),
    ("sweep_unknown_parameter", SMALL + '[sweep]\nparameter = "mass"\nvalues = [1.0]\n',
     "key 'sweep.parameter': expected a numeric parameter of the acrobot model"),
    ("malformed_toml", edit(SMALL, "n = 8", "n = 8 ="), "invalid TOML: "),
    # A missing folder is created (issue 18); one that cannot be (a file is in the way) is
    # refused before the run.
    ("output_path_folder_is_a_file", SMALL + '[output]\npath = "bad.toml/out.npz"\n',
     "key 'output.path': the output folder 'bad.toml' is a file, not a folder"),
    # Controller kinds with references (issue 5): keys named, one line each.
    ("joint_pd_unknown_key",
     edit(CHAIN, "natural_frequency = 5.0", "natural_frequency = 5.0\nkpp = 1"),
     "key 'controller.kpp': unknown key (did you mean 'kp'?)"),
    ("gains_given_and_computed", edit(FLEX, "kd = 40.0", "kd = 40.0\nnatural_frequency = 3.0"),
     "key 'controller': give either 'kp' and 'kd' or 'natural_frequency'"),
    ("gain_missing_its_pair", edit(FLEX, "kd = 40.0\n", ""),
     "key 'controller.kd': missing required key (with the other gain)"),
    ("gain_wrong_length", edit(FLEX, "kp = 400.0", "kp = [400.0, 1.0]"),
     "key 'controller.kp': expected a number or a list of 1 numbers, got 2"),
    ("reference_unknown_key", edit(FLEX, "q1 = [1.0]", "q1 = [1.0]\nq2 = [2.0]"),
     "key 'reference.q2': unknown key"),
    ("reference_key_of_other_kind", edit(FLEX, "q1 = [1.0]", "q1 = [1.0]\nt_step = 0.5"),
     "key 'reference.t_step': not accepted with kind = \"quintic\" (it belongs to kind = "
     "\"step\")"),
    ("reference_wrong_length", edit(FLEX, "q1 = [1.0]", "q1 = [1.0, 2.0]"),
     "key 'reference.q1': expected a list of 1 numbers (one per joint), got 2"),
    ("reference_unknown_kind", edit(FLEX, 'kind = "quintic"', 'kind = "spline"'),
     "key 'reference.kind': expected one of \"setpoint\", \"step\", \"quintic\", \"sinusoid\""),
    ("shaper_kind", edit(FLEX, 'kind = "zv"', 'kind = "zvdd"'),
     "key 'reference.shaper.kind': expected one of \"zv\", \"zvd\", got \"zvdd\" (a string)"),
    ("shaper_missing_omega", edit(FLEX, "omega_n = 8.93, ", ""),
     "key 'reference.shaper.omega_n': missing required key"),
    ("shaper_unknown_key", edit(FLEX, "zeta = 0.05", "zeta = 0.05, omega = 3"),
     "key 'reference.shaper.omega': unknown key (did you mean 'omega_n'?)"),
    ("strain_needs_setpoint", edit(FLEX, 'kind = "computed_torque"\nkp = 400.0\nkd = 40.0',
                                   'kind = "joint_pd_strain"\nkp = 50.0\nkd = 8.0'),
     "key 'reference.kind': controller kind = \"joint_pd_strain\" regulates to a set point"),
    ("strain_unknown_key", edit(CHAIN.replace('kind = "joint_pd"\nnatural_frequency = 5.0',
                                              'kind = "joint_pd_strain"\nkp = 5.0\nkd = 1.0'),
                                "kd = 1.0", "kd = 1.0\nksp = 1.0"),
     "key 'controller.ksp': unknown key (did you mean 'ks'?)"),
    ("strain_needs_one_link", CHAIN.replace('kind = "joint_pd"\nnatural_frequency = 5.0',
                                            'kind = "joint_pd_strain"\nkp = 5.0\nkd = 1.0'),
     "key 'controller': model = n_joints = 2, nu = 2, nq = 4 is invalid: expected a single "
     "actuated flexible link"),
    ("computed_torque_underactuated", edit(SMALL, 'kind = "state_feedback"\nlqr = { Q = [1.0, '
                                           '1.0, 1.0, 1.0], R = [1.0] }\nequilibrium = "upright"',
                                           'kind = "computed_torque"\nkp = 1.0\nkd = 1.0'),
     "key 'controller': model = 1 of 2 joints actuated is invalid: expected every joint "
     "actuated"),
    ("swing_up_unknown_key", edit(SMALL, 'kind = "state_feedback"\nlqr = { Q = [1.0, 1.0, 1.0, '
                                  '1.0], R = [1.0] }', 'kind = "swing_up"\nk4 = 1.0'),
     "key 'controller.k4': unknown key"),
    ("swing_up_needs_acrobot", edit(FLEX, 'kind = "computed_torque"\nkp = 400.0\nkd = 40.0',
                                    'kind = "swing_up"').replace('kind = "quintic"\nq0 = [0.0]\n'
                                    'q1 = [1.0]\nduration = 0.2\n', 'state = "hanging"\n'),
     "key 'controller': swing_up needs a two-link arm with one input"),
    ("state_feedback_needs_setpoint",
     edit(FLEX, 'kind = "computed_torque"\nkp = 400.0\nkd = 40.0',
          'kind = "state_feedback"\nK = [[1, 0, 0, 0, 1, 0, 0, 0]]'),
     "key 'reference.kind': controller kind = \"state_feedback\" regulates to a set point"),
    ("pfl_wrong_gain_type",
     edit(SMALL, 'kind = "state_feedback"\nlqr = { Q = [1.0, 1.0, 1.0, 1.0], R = [1.0] }\n'
          'equilibrium = "upright"', 'kind = "collocated_pfl"\nkp = "high"\nkd = 1'),
     "key 'controller.kp': expected a number or a list of numbers >= 0, got \"high\" (a string)"),
    # planar_chain: links as an array of tables.
    ("chain_missing_links", edit(CHAIN, "[[model.links]]", "[[model.linkz]]"),
     "key 'model.linkz': unknown key (did you mean 'links'?)"),
    ("chain_no_links", CHAIN[: CHAIN.index("[[model.links]]")] + CHAIN[CHAIN.index("[reference]"):],
     "key 'model.links': missing required key"),
    ("chain_link_unknown_key", edit(CHAIN, "length = 0.6", "length = 0.6\nstiffness = 3.0"),
     "key 'model.links[1].stiffness': unknown key"),
    ("chain_link_other_kind", edit(CHAIN, "length = 0.6", "length = 0.6\nmodes = 2"),
     "key 'model.links[1].modes': not accepted with kind = \"rigid\" (it belongs to kind = "
     "\"flexible\")"),
    ("chain_link_missing_key", edit(CHAIN, "flexural_rigidity = 50.0\n", ""),
     "key 'model.links[0].flexural_rigidity': missing required key"),
    ("chain_link_kind", edit(CHAIN, 'kind = "rigid"', 'kind = "elastic"'),
     "key 'model.links[1].kind': expected one of \"rigid\", \"flexible\""),
    ("chain_link_bad_value", edit(CHAIN, "mass = 0.5", "mass = -0.5"),
     "key 'model.links[1].mass': expected a number > 0, got -0.5"),
    ("chain_reference_length", edit(CHAIN, "state = [0.5, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
                                    'kind = "step"\nbefore = [0.0]\nafter = [1.0]'),
     "key 'reference.before': expected a list of 2 numbers (one per joint), got 1"),
]  # fmt: skip


def single_error_line(stderr: str) -> str:
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("flexarm: error: "), stderr
    return lines[0]


@pytest.fixture(scope="module")
def bad_runs(tmp_path_factory):
    """Runs every case of CASES, four subprocesses at a time (each is mostly interpreter
    start-up), each in its own folder: name -> (CompletedProcess, folder)."""

    def one(case):
        name, text, _ = case
        folder = tmp_path_factory.mktemp(name)
        (folder / "bad.toml").write_text(text)
        return name, (run_cli("rollout", "bad.toml", cwd=folder), folder)

    # The base folder is made lazily and not thread-safely: make it before the threads.
    tmp_path_factory.getbasetemp()
    with ThreadPoolExecutor(max_workers=4) as pool:
        return dict(pool.map(one, CASES))


@pytest.mark.parametrize("name, text, fragment", CASES, ids=[c[0] for c in CASES])
def test_bad_spec(bad_runs, name, text, fragment):
    proc, tmp_path = bad_runs[name]
    assert proc.returncode == 2, proc.stderr
    line = single_error_line(proc.stderr)
    assert line.startswith("flexarm: error: bad.toml: "), line
    assert fragment in line, line
    assert proc.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_exact_message_of_an_out_of_range_parameter(tmp_path):
    spec = tmp_path / "SPEC.toml"
    spec.write_text(CASES[7][1])
    proc = run_cli("rollout", "SPEC.toml", cwd=tmp_path)
    assert (
        proc.stderr == "flexarm: error: SPEC.toml: key 'model.m1': expected a number > 0, got -1\n"
    )


def test_malformed_toml_names_the_line(tmp_path):
    (tmp_path / "bad.toml").write_text("[model]\npreset = \n")
    proc = run_cli("rollout", "bad.toml", cwd=tmp_path)
    line = single_error_line(proc.stderr)
    assert proc.returncode == 2 and "invalid TOML" in line and "line 2" in line, line


@pytest.mark.parametrize("kind", ["missing", "directory", "binary"])
def test_unreadable_spec(tmp_path, kind):
    if kind == "directory":
        (tmp_path / "spec.toml").mkdir()
    elif kind == "binary":
        (tmp_path / "spec.toml").write_bytes(b"\xff\xfe\x00model")
    before = sorted(p.name for p in tmp_path.iterdir())
    proc = run_cli("rollout", "spec.toml", cwd=tmp_path)
    assert proc.returncode == 2
    line = single_error_line(proc.stderr)
    assert line.startswith("flexarm: error: spec.toml: "), line
    expect = {"missing": "cannot read the spec: No such file",
              "directory": "cannot read the spec: Is a directory",
              "binary": "not a UTF-8 text file"}[kind]  # fmt: skip
    assert expect in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_output_in_missing_folder(tmp_path):
    # Issue 18: `rollout -o` creates the output folder, as `demo -o` does.
    (tmp_path / "ok.toml").write_text(SMALL)
    proc = run_cli("rollout", "ok.toml", "-o", "missing/out.npz", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "missing").iterdir()) == [
        "out.metrics.parquet",
        "out.npz",
    ]
    # A folder that cannot be made (a file in the way) is one line, before the run.
    proc = run_cli("rollout", "ok.toml", "-o", "ok.toml/out.npz", cwd=tmp_path)
    assert proc.returncode == 2
    line = single_error_line(proc.stderr)
    assert line == "flexarm: error: -o: the output folder 'ok.toml' is a file, not a folder", line


def test_output_must_be_npz(tmp_path):
    (tmp_path / "ok.toml").write_text(SMALL)
    proc = run_cli("rollout", "ok.toml", "-o", "out.h5", cwd=tmp_path)
    assert proc.returncode == 2
    assert "expected a path ending in .npz" in single_error_line(proc.stderr)


def test_plot_of_a_missing_results_file(tmp_path):
    proc = run_cli("plot", "nothing.npz", cwd=tmp_path)
    assert proc.returncode == 2
    assert "nothing.npz: cannot read" in single_error_line(proc.stderr)
    assert list(tmp_path.iterdir()) == []
