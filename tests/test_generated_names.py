"""Names and descriptions reach generated code (the kernel modules, the C kernels, the FMUs'
slave scripts) only as escaped string literals, whatever they hold and however they came (a
file, ``Layout.from_dict``, the Python API, a plan made by hand); text an XML file cannot hold
is refused when the layout is made (docs/reliability.md)."""
from __future__ import annotations

import ast
import dataclasses

import pytest

from pneumaroll import kernel as kernel_mod
from pneumaroll.kernel_c import c_source
from pneumaroll.kernel_modules import module_text
from pneumaroll.kernel_source import kernel_source
from pneumaroll.layout import OE, Layout, LayoutError
from pneumaroll.plan import NetworkPlan


def _hostile(marker):
    """Names that would close the kernel module's docstring (or a string) and run code."""
    code = f"__import__('pathlib').Path({str(marker)!r}).write_text('ran')"
    return [f'x"""\n{code}\n"""', f"x'''\n{code}\n'''", f'x"\\\n{code}#', f"x\\'; {code}; '"]


@pytest.mark.parametrize("which", range(4))
def test_a_layout_name_that_closes_the_docstring_runs_no_code(tmp_path, which):
    """The generated kernel module (compiled now, or written into an FMU) and the C kernel
    carry a hostile layout name as data: compiling and running them writes no marker."""
    marker = tmp_path / "ran"
    name = _hostile(marker)[which]
    plan = dataclasses.replace(NetworkPlan.from_layout(OE), layout=name)
    source = kernel_source(plan)
    assert repr(name) in ast.get_docstring(ast.parse(source), clean=False)  # all of it, as data
    make = kernel_mod.kernel_factory(plan)  # compiled and executed as the stepper does
    assert callable(make) and not marker.exists()
    tree = ast.parse(module_text(plan))  # the module an FMU build writes
    assert repr(name) in ast.get_docstring(tree, clean=False)
    assert not [n for n in ast.walk(tree) if isinstance(n, ast.Call)
                and ast.unparse(n.func) == "__import__"]
    if which == 0:  # the C kernel holds no name (translating it takes a few seconds)
        assert "pathlib" not in c_source(plan)
    assert not marker.exists()


@pytest.mark.parametrize("which", range(4))
def test_a_hostile_name_from_a_dict_is_refused_or_escaped(tmp_path, which):
    """``Layout.from_dict`` (the Python API's way in): the name check refuses such a name in one
    line; were it let through, the kernels it generates run no code."""
    marker = tmp_path / "ran"
    doc = OE.to_dict()
    doc["name"] = _hostile(marker)[which]
    try:
        layout = Layout.from_dict(doc)
    except LayoutError as exc:
        assert "\n" not in str(exc)  # one line (the name shown escaped)
        return
    kernel_mod.kernel_factory(NetworkPlan.from_layout(layout))
    assert not marker.exists()


def test_a_description_with_quotes_reaches_the_slave_script_as_a_literal():
    """The FMU's slave script holds the layout's description and document as Python literals
    (``repr``): quotes, triple quotes, backslashes and newlines come back as written."""
    from pneumaroll.fmus.builder.build import slave_script
    from pneumaroll.fmus.builder.layout_fmu import layout_row, model_name
    doc = OE.to_dict()
    doc.update(name="quoted", description='say """hi"""\n\\ and \'bye\'')
    layout = Layout.from_dict(doc)
    _, source = slave_script(model_name(layout), row=layout_row(layout))
    tree = ast.parse(source)
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef))
    values = {t.targets[0].id: ast.literal_eval(t.value) for t in cls.body
              if isinstance(t, ast.Assign)}
    assert values["model_description"].endswith(doc["description"])
    assert values["layout_document"]["description"] == doc["description"]


@pytest.mark.parametrize("field, text", [("description", "a\u0001b"), ("description", "\x00"),
                                         ("description", "\ud800"), ("name", "oe\x1b")])
def test_text_xml_cannot_hold_is_refused_when_the_layout_is_made(field, text):
    """A control character in a layout's description (or name) is refused in one line when the
    layout is made, not as an ExpatError when its FMU is built."""
    doc = OE.to_dict()
    doc[field] = text
    with pytest.raises(LayoutError) as caught:
        Layout.from_dict(doc)
    assert "\n" not in str(caught.value) and ("control character" in str(caught.value)
                                               or "name" in str(caught.value))


def test_the_layout_command_refuses_a_control_character_in_one_line(tmp_path, capsys):
    """``pneumaroll layout`` and ``build-fmus --layout`` read the file the same way: the
    ``\\u0001`` description is one line, exit 2, and nothing is built."""
    from pathlib import Path

    from pneumaroll.orchestrator.cli import main
    example = Path(__file__).resolve().parent.parent / "examples" / "layouts" / "balanced_aux.toml"
    text = example.read_text().replace('description = "', 'description = "\\u0001', 1)
    path = tmp_path / "ctl.toml"
    path.write_text(text)
    for command in (["layout", str(path)],
                    ["build-fmus", "--layout", str(path), "--out", str(tmp_path / "fmus")]):
        assert main(command) == 2
        err = capsys.readouterr().err.strip()
        assert "control character '\\x01'" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "fmus").exists()


def test_a_scenario_description_xml_cannot_hold_is_refused_when_read():
    """A scenario's description reaches the SSP files (export-ssp): refused when read."""
    from pneumaroll.orchestrator.inputs.scenarios import ScenarioError, from_dict
    with pytest.raises(ScenarioError, match=r"description holds the control character '\\x01'"):
        from_dict({"name": "s", "description": "a\u0001", "stop_time": 1.0})


def test_the_model_description_writer_refuses_text_xml_cannot_hold():
    """The last net: a description element holding a control character is refused by name
    before the file is written (the readers refuse such text first)."""
    from xml.etree.ElementTree import Element, SubElement

    from pneumaroll.fmus.runtime.model_description import check_xml_text
    from pneumaroll.naming import xml_illegal
    root = Element("fmiModelDescription", description="fine\ttext")
    check_xml_text(root, xml_illegal)
    SubElement(root, "Category", name="x", description="bell\x07")
    with pytest.raises(ValueError, match=r"Category description holds the control character '\\x07'"):
        check_xml_text(root, xml_illegal)
