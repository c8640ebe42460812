"""The README stays true: its two commands match .ci/run, and its mapping example loads."""
import json
import re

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
