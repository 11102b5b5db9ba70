"""The package root's public names all resolve, and the heavy ones load only when used."""

import subprocess
import sys

import labyrinth_core


def test_every_public_name_resolves():
    for name in labyrinth_core.__all__:
        assert getattr(labyrinth_core, name) is not None, name
    assert set(labyrinth_core.__all__) <= set(dir(labyrinth_core))
    assert set(labyrinth_core._LAZY) <= set(labyrinth_core.__all__)  # every lazy name is public


def test_unknown_name_is_an_attribute_error():
    try:
        labyrinth_core.no_such_thing  # noqa: B018
    except AttributeError as exc:
        assert "no_such_thing" in str(exc)
    else:
        raise AssertionError("expected AttributeError")


def test_importing_the_root_loads_no_learner_and_no_plotting():
    code = (
        "import sys, labyrinth_core; "
        "print(any(m in sys.modules for m in ('labyrinth_core.learning', 'labyrinth_core.segmentation', 'matplotlib', 'viser')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
