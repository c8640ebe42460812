"""The README stays true: its two commands match .ci/run, and its mapping example loads."""
import json
import re
from pathlib import Path

from conftest import ROOT


def test_readme_starts_with_the_two_commands_and_ci_runs_the_test_one():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```bash\n(.*?)\n```", text, re.S)
    run_cmd, test_cmd = blocks[0].strip(), blocks[1].strip()
    assert run_cmd.endswith("shipid dashboard") and "pip install" in run_cmd
    assert "pytest" in test_cmd and "pip install" in test_cmd
    assert text.index("```bash") < text.index("\n## ")  # the commands come first
    assert test_cmd in (ROOT / ".ci" / "run").read_text()


def test_readme_mapping_example_is_a_valid_mapping(tmp_path):
    from shipid.engine.io import ColumnMapping

    text = (ROOT / "README.md").read_text()
    doc = json.loads(re.findall(r"```json\n(.*?)\n```", text, re.S)[0])
    p = tmp_path / "map.json"
    p.write_text(json.dumps(doc))
    m = ColumnMapping.from_json(p)
    assert m.rudder_sign == "port" and m.lat is not None


def test_readme_python_api_example_runs(tmp_path, monkeypatch, capsys):
    """The README's Python API example, executed as written (in an empty folder)."""
    import math

    text = (ROOT / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)\n```", text, re.S)[0]
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("FitResult(set 'lar35', ship 'kvlcc2'") and "rank" in out[0]
    assert out[1] == "[%r, 'kg']" % ns["table"].loc["Yvdot", "primed"]
    assert out[2].startswith("Metrics(turning: advance") and "tactical diameter" in out[2]
    # the fitted set reproduces the MMG reference turn to port within the thesis §8.1 class (3 %)
    td = float(out[3])
    assert math.isclose(td, 3.10, rel_tol=0.03), td
    assert (tmp_path / "coeffs.json").is_file() and (tmp_path / "coeffs.csv").is_file()
    assert ns["again"].coefficients == ns["fit"].coefficients


def test_readme_documents_every_ship_file_field():
    """The README's ship-file table is the schema the reader validates with (engine/ship/schema.py)."""
    from shipid.engine.ship.schema import markdown_table

    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- ship-file fields:", 1)[1].split("-->", 1)[1].split("<!-- end ship-file fields -->")[0]
    assert block.strip() == markdown_table().strip()


def test_every_field_the_reader_accepts_is_documented(tmp_path):
    """A field missing from the schema would be rejected as unknown; a field the schema lists but
    the reader never reads is caught here: load a preset with every documented field written out."""
    import tomllib

    from shipid.engine.ship import load_ship, preset_toml
    from shipid.engine.ship.schema import FIELDS

    doc = tomllib.loads(preset_toml("kvlcc2"))
    # [envelope] only in identified ship files (fit --ship-out): test_mmg_form reads every field of it
    sections = {f.section for f in FIELDS if f.section} - {"envelope"}
    assert set(doc) - {"name", "description", "scale"} == sections
    for f in FIELDS:
        if f.section and f.section != "envelope":
            assert f.key in doc[f.section] or f.key in ("m", "I_zG"), (f.section, f.key)
    p = tmp_path / "x.toml"
    p.write_text(preset_toml("kvlcc2"))
    assert load_ship(str(p)).particulars.C_b == 0.81


def test_readme_command_line_examples_run(tmp_path):
    """Every command of the README's "Command line" block, run as written with bash in an empty
    folder (the dashboard, which serves until stopped, is only checked to parse its arguments)."""
    import os
    import subprocess
    import sys

    text = (ROOT / "README.md").read_text()
    block = text.split("## Command line", 1)[1]
    block = re.findall(r"```bash\n(.*?)\n```", block, re.S)[0]
    commands = [c.strip() for c in block.replace("\\\n", " ").splitlines() if c.strip()]
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    assert commands[0].startswith("shipid samples --out sample_tracks")
    ran = 0
    for cmd in commands:
        cmd = cmd.split("  #")[0].strip()
        if cmd.startswith("shipid dashboard"):
            from shipid.engine.cli import build_parser

            args = build_parser().parse_args(cmd.split()[1:])
            assert args.command == "dashboard"
            continue
        r = subprocess.run(["bash", "-c", cmd], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, f"{cmd}\n{r.stdout[-1500:]}\n{r.stderr}"
        ran += 1
    assert ran >= 9 and (tmp_path / "validation.png").is_file() and (tmp_path / "coeffs.csv").is_file()
