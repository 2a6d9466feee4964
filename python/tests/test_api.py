"""The stubs (lbcbf.pyi) and docstrings cover everything the module exposes."""

import ast
import pathlib

import lbcbf

STUB = pathlib.Path(__file__).resolve().parents[1] / "lbcbf.pyi"


def stub_names():
    tree = ast.parse(STUB.read_text())
    top, members = set(), {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            top.add(node.name)
            members[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)} | {
                n.target.id for n in node.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
            }
            for base in node.bases:
                if isinstance(base, ast.Name) and base.id in members:
                    members[node.name] |= members[base.id]
        elif isinstance(node, ast.FunctionDef):
            top.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            top |= {t.id for t in targets if isinstance(t, ast.Name)}
    return top, members


def test_stubs_cover_the_module():
    top, members = stub_names()
    public = {n for n in dir(lbcbf) if not n.startswith("_")} - {"lbcbf"}
    assert public <= top, f"not in lbcbf.pyi: {public - top}"
    for name in public:
        obj = getattr(lbcbf, name)
        assert obj.__doc__, f"{name} has no docstring"
        if isinstance(obj, type) and not issubclass(obj, BaseException):
            exposed = {m for m in vars(obj) if not m.startswith("_")}
            missing = exposed - members[name]
            assert not missing, f"{name}: not in lbcbf.pyi: {missing}"
            for m in exposed:
                assert getattr(obj, m).__doc__, f"{name}.{m} has no docstring"
