"""The README's Python example runs as written."""

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[2] / "README.md"


def test_readme_python_block_runs():
    text = README.read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    scope = {}
    exec(compile(block, "README.md", "exec"), scope)
    u, info = scope["u"], scope["info"]
    model = scope["model"]
    assert (u >= model.u_min).all() and (u <= model.u_max).all()
    assert info["status"] == "modified" and info["h"] >= 0  # it brakes in front of the post
