"""Attacks on `flexarm rollout` (issue 13, issue 18): bad write targets, a full disk, corrupt
parts folders under `--resume`, oversized or overflowing specs. Every case must end with exit
status 2 and one `flexarm: error:` line naming the argument, file or key (never a traceback),
or, for the cases that must work, with the files it promises. The command runs in-process
(`flexarm.cli.main`) in one child for all cases, each in its own folder."""

from __future__ import annotations

import os

import pytest
from helpers import acrobot_lqr_spec
from reliability_harness import Case, assert_all_survive, run_cases

SPEC = acrobot_lqr_spec(
    dt=0.01, steps=100, record_every=10, half_width="[0.02, 0.02, 0.05, 0.05]", n=4
)

SETUP = f"""
import contextlib, errno, io, json, os, pathlib, tempfile
import pyarrow.parquet as pq
from flexarm.cli import main
from flexarm.cli.spec import load
from flexarm._io import load_npz
SPEC = {SPEC!r}
tmp = pathlib.Path(tempfile.mkdtemp())
spec = tmp / "s.toml"
spec.write_text(SPEC)
def write_spec(extra, name="x.toml"):
    path = tmp / name
    path.write_text(SPEC + extra)
    return path
def cli(*args):
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        rc = main([str(a) for a in args] + ["--quiet"])
    return rc, err.getvalue()
def refused(rc, err, *names):
    lines = err.strip().splitlines()
    return (rc == 2 and len(lines) == 1 and lines[0].startswith("flexarm: error:")
            and all(n in lines[0] for n in names)) or (rc, err)
def resume(s):
    return cli("rollout", s, "-o", tmp / "c.npz", "--resume")
def parts_of(chunks_done, make_part):
    # A chunked run's parts folder (2 chunks of 2) with a manifest listing `chunks_done`.
    s = write_spec("[output]\\nchunk = 2\\n", "c.toml")
    folder = tmp / "c.npz.parts"
    folder.mkdir()
    manifest = {{"spec_sha256": load(s).metadata["spec_sha256"], "n_rollouts": 4,
                "chunk": 2, "n_chunks": 2, "done": chunks_done}}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    make_part(folder / "part-00000.npz")
    return s, folder
"""


def case(name: str, body: str) -> Case:
    # `outcome` must be True; otherwise it is what happened (rc and stderr, ...), reported.
    check = "\nif outcome is not True:\n    raise AssertionError(repr(outcome))\nresult = True\n"
    return Case(name, SETUP + body + check, None)


TARGETS = [
    case(
        "-o is a directory",
        "(tmp / 'd.npz').mkdir()\n"
        "outcome = refused(*cli('rollout', spec, '-o', tmp / 'd.npz'), '-o', 'directory')",
    ),
    case(
        "output.path is a directory",
        "(tmp / 'd.npz').mkdir()\n"
        's = write_spec(f\'[output]\\npath = "{tmp / "d.npz"}"\\n\')\n'
        "outcome = refused(*cli('rollout', s), 'output.path', 'directory')",
    ),
    case(
        "metrics target is a directory",
        "(tmp / 'm.metrics.parquet').mkdir()\n"
        "outcome = refused(*cli('rollout', spec, '-o', tmp / 'm.npz'), 'directory')",
    ),
    case(
        "--plot is a directory",
        "(tmp / 'p.png').mkdir()\n"
        "outcome = refused(*cli('rollout', spec, '-o', tmp / 'r.npz', '--plot', tmp / 'p.png'),"
        " '--plot', 'directory')\n"
        "outcome = outcome if not (tmp / 'r.npz').exists() else 'ran before refusing'",
    ),
    case("-o not .npz", "outcome = refused(*cli('rollout', spec, '-o', tmp / 'r.txt'), '.npz')"),
    case(
        ".parts is a file",
        "(tmp / 'f.npz.parts').write_text('x')\n"
        "outcome = refused(*cli('rollout', spec, '-o', tmp / 'f.npz'), 'f.npz.parts', 'file')",
    ),
    case(
        "folder is a file",
        "(tmp / 'file').write_text('x')\n"
        "outcome = refused(*cli('rollout', spec, '-o', tmp / 'file' / 'r.npz'), '-o')",
    ),
    # Issue 18: the folder of -o is created, as `demo -o` does.
    case(
        "-o creates its folder",
        "rc, err = cli('rollout', spec, '-o', tmp / 'a' / 'b' / 'r.npz')\n"
        "outcome = rc == 0 and (tmp / 'a/b/r.npz').is_file() and "
        "(tmp / 'a/b/r.metrics.parquet').is_file() or (rc, err)",
    ),
    # Files get the user's umask (0o640 under umask 027), not mkstemp's 0600.
    case(
        "umask",
        "old = os.umask(0o027)\n"
        "rc, err = cli('rollout', spec, '-o', tmp / 'u.npz')\nos.umask(old)\n"
        "modes = {(tmp / n).stat().st_mode & 0o777 for n in ('u.npz', 'u.metrics.parquet')}\n"
        "outcome = rc == 0 and modes == {0o640} or (rc, err, modes)",
    ),
    # The pair carries one run id; a temporary of a killed writer (pid gone) is removed,
    # one of a live writer (ours) kept.
    case(
        "pair and stale temps",
        "dead = tmp / '.p.npz.999999999.abc.tmp'\n"
        "dead.write_text('x')\nlive = tmp / f'.p.npz.{os.getpid()}.abc.tmp'\nlive.write_text('x')\n"
        "rc, err = cli('rollout', spec, '-o', tmp / 'p.npz')\n"
        "_, meta = load_npz(tmp / 'p.npz')\n"
        "schema = pq.read_schema(tmp / 'p.metrics.parquet')\n"
        "table_id = schema.metadata[b'flexarm.run_id'].decode()\n"
        "outcome = (rc == 0 and meta['run_id'] == table_id and not dead.exists()"
        " and live.exists()) or (rc, err)",
    ),
    # A full disk (the writer gets ENOSPC) is one line; nothing is left behind.
    case(
        "disk full",
        "import numpy\nreal = numpy.savez_compressed\n"
        "def full(*a, **k):\n    raise OSError(errno.ENOSPC, 'No space left on device')\n"
        "numpy.savez_compressed = full\n"
        "try:\n    rc, err = cli('rollout', spec, '-o', tmp / 'full.npz')\n"
        "finally:\n    numpy.savez_compressed = real\n"
        "left = sorted(p.name for p in tmp.iterdir() if p.name.startswith(('full', '.full')))\n"
        "outcome = refused(rc, err, 'full.npz', 'disk is full')\n"
        "outcome = outcome if not left else left",
    ),
]
if os.geteuid() != 0:  # root may write into a read-only folder
    TARGETS.append(
        case(
            "read-only folder",
            "(tmp / 'ro').mkdir(mode=0o500)\n"
            "outcome = refused(*cli('rollout', spec, '-o', tmp / 'ro' / 'r.npz'), "
            "'not writable')",
        )
    )

FRESH = ("--resume", "start afresh")
RESUME = [
    case(
        "truncated part",
        "s, f = parts_of([0], lambda p: p.write_bytes(b'PK\\x03\\x04trunc'))\n"
        "outcome = refused(*resume(s), 'part-00000.npz', *FRESH)".replace(
            "*FRESH", ", ".join(map(repr, FRESH))
        ),
    ),
    case(
        "pickled part",
        "import numpy\n"
        "s, f = parts_of([0], lambda p: numpy.savez(p, x=numpy.array([{}], dtype=object)))\n"
        "outcome = refused(*resume(s), 'part-00000.npz', 'start afresh')",
    ),
    case(
        "part is a directory",
        "s, f = parts_of([0], lambda p: p.mkdir())\n"
        "outcome = refused(*resume(s), 'part-00000.npz', 'start afresh')",
    ),
    case(
        "done not a list",
        "s, f = parts_of('all', lambda p: None)\n"
        "outcome = refused(*resume(s), 'done', 'start afresh')",
    ),
    case(
        "done out of range",
        "s, f = parts_of([7], lambda p: None)\n"
        "outcome = refused(*resume(s), 'done', 'start afresh')",
    ),
    case(
        "manifest not JSON",
        "s, f = parts_of([0], lambda p: None)\n"
        "(f / 'manifest.json').write_text('{')\n"
        "outcome = refused(*resume(s), 'manifest.json', 'start afresh')",
    ),
    case(
        "manifest a list",
        "s, f = parts_of([0], lambda p: None)\n"
        "(f / 'manifest.json').write_text('[1]')\n"
        "outcome = refused(*resume(s), 'manifest.json', 'start afresh')",
    ),
    case(
        "part of another chunking",
        "import numpy\n"
        "from flexarm._io import save_npz\n"
        "s, f = parts_of([0], lambda p: save_npz(p, {'lo': 0, 'hi': 3}, x=numpy.zeros((3, 2))))\n"
        "outcome = refused(*resume(s), 'part-00000.npz', 'start afresh')",
    ),
]

SPECS = [
    case(
        "n = 10**9",
        "s = write_spec('').__class__(write_spec('', 'n.toml'))\n"
        "s.write_text(SPEC.replace('n = 4', 'n = 1000000000'))\n"
        "outcome = refused(*cli('rollout', s), 'initial', 'GiB')",
    ),
    case(
        "sweep of 10**15",
        's = write_spec(\'[sweep]\\nparameter = "m2"\\nkind = "linspace"\\n'
        "start = 7.0\\nstop = 9.0\\nn = 1000000000000000\\n')\n"
        "outcome = refused(*cli('rollout', s), 'sweep', 'GiB')",
    ),
    case(
        "grid 1e6 x 1e6",
        "s = tmp / 'g.toml'\n"
        "s.write_text(SPEC.split('[initial]')[0] + '[initial]\\nkind = \"grid\"\\n"
        "axes = { theta1 = { offset = [-0.1, 0.1], n = 1000000 }, theta2 = { offset = "
        "[-0.1, 0.1], n = 1000000 } }\\n')\n"
        "outcome = refused(*cli('rollout', s), 'initial', 'GiB')",
    ),
    case(
        "duration / dt overflow",
        "s = tmp / 'd.toml'\n"
        "s.write_text(SPEC.replace('dt = 0.01\\nsteps = 100\\nrecord_every = 10', "
        "'dt = 1e-300\\nduration = 1e300\\nrecord_every = 1'))\n"
        "outcome = refused(*cli('rollout', s), 'simulation.duration')",
    ),
    case(
        "nested 3000 deep",
        "s = tmp / 'deep.toml'\n"
        "s.write_text(SPEC + 'junk = ' + '[' * 3000 + ']' * 3000 + '\\n')\n"
        "outcome = refused(*cli('rollout', s), 'nested too deeply')",
    ),
]


@pytest.mark.parametrize("cases", [TARGETS, RESUME, SPECS], ids=["targets", "resume", "specs"])
def test_cli_attacks(cases) -> None:
    assert_all_survive(cases, run_cases(cases, timeout=300))
