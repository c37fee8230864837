"""The package face is lazy: importing a part of pcpg loads only what that part needs."""

from __future__ import annotations

import json
import subprocess
import sys

import pcpg


def _modules_after(code: str) -> set[str]:
    probe = f"import sys; {code}; import json; print(json.dumps(sorted(sys.modules)))"
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return set(json.loads(r.stdout.splitlines()[-1]))


def test_every_public_name_resolves_and_is_listed():
    for name in pcpg.__all__:
        assert getattr(pcpg, name) is not None, name
        assert name in dir(pcpg)
    try:
        pcpg.no_such_name  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:
        raise AssertionError("an unknown attribute must raise AttributeError")


def test_importing_the_package_or_the_pattern_loads_neither_the_learner_nor_the_loaders():
    bare = _modules_after("import pcpg")
    assert "numpy" not in bare and "pcpg.learning" not in bare
    pattern = _modules_after("import pcpg.pattern")
    assert not {"pcpg.learning", "pcpg.loaders", "pcpg.batch", "pcpg.sim", "scipy"} & pattern
    # what the learner needs still arrives when it is used
    learn = _modules_after("import pcpg; pcpg.learn")
    assert "pcpg.learning" in learn


def test_loading_a_recording_module_does_not_load_scipy_signal():
    mods = _modules_after("import pcpg.cleaning")
    assert "scipy.signal" not in mods


def test_the_command_line_imports_only_what_the_command_needs():
    """pcpg --version and --help load neither numpy nor the core; a command loads its own needs."""
    def imported(*args):
        r = subprocess.run([sys.executable, "-X", "importtime", "-m", "pcpg", *args], capture_output=True, text=True,
                           timeout=120)
        assert r.returncode == 0, r.stderr
        return {line.rsplit("|", 1)[-1].strip() for line in r.stderr.splitlines() if line.startswith("import time:")}

    for args in (["--version"], ["--help"], ["inspect", "--help"]):
        mods = imported(*args)
        assert "numpy" not in mods and "pcpg._core" not in mods and "pcpg.options" not in mods, args
    assert "pcpg.options" in imported("learn", "--help")  # its flags come from the options classes
