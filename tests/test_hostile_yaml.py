"""Hostile YAML (docs/hostile.md): alias bombs, recursive aliases, duplicate keys, binary
and unknown tags, in scenes, workflow configs, sweep configs, --set values and the
explorer's Load. Each is refused before anything is built, naming the file and line."""
from __future__ import annotations

import json
import time

import numpy as np
import pytest
from hostile import assert_refused, leftovers, run_cli

from volpipe.safe_yaml import MAX_NODES, YAMLInputError, load_yaml
from volpipe.scene import Scene, SceneError
from volpipe.volume import Grid, Timestep, Volume

SCENE = "fields: [v]\ntransfer: {v: {range: [0, 1]}}\n"
BOMB = ('a: &a ["x","x","x","x","x","x","x","x","x"]\n'
        + "".join(f"{c}: &{c} [{','.join(['*' + p] * 9)}]\n"
                  for p, c in zip("abcdefgh", "bcdefghi")))
HOSTILE = {  # name: (text, words the message must hold)
    "bomb": (SCENE + BOMB, ["line 9", "alias *f", "expands to", f"{MAX_NODES}", "expected"]),
    "recursive": (SCENE + "name: &n [1, *n]\n", ["line 3", "alias *n", "recursive", "expected"]),
    "duplicate": (SCENE + "render: {step: 0.25, jitter: true, seed: 3}\nrender: {step: 1}\n",
                  ["line 4", "duplicate key 'render'", "first at line 3", "expected"]),
    "binary": (SCENE + "name: !!binary aGVsbG8=\n", ["line 3", "binary", "expected"]),
    "python": (SCENE + "name: !!python/object/apply:os.system ['true']\n",
               ["line 3", "python/object/apply:os.system", "expected"]),
    "app_tag": (SCENE + "name: !mine hello\n", ["line 3", "'!mine'", "expected"]),
    "set": (SCENE + "name: !!set {a, b}\n", ["line 3", "set", "expected"]),
    "syntax": (SCENE + "render: {step: [\n", ["line", "not valid YAML"]),
    "deep": (SCENE + "name: " + "[" * 5000 + "]" * 5000 + "\n", ["line 3", "nested deeper",
                                                                 "expected"]),
}


@pytest.fixture(scope="module")
def volume(tmp_path_factory):
    from volpipe.io import write
    p = tmp_path_factory.mktemp("hy") / "v.vti"
    g = Grid((6, 6, 6))
    write(Timestep({"v": Volume(np.linspace(0, 1, 216, dtype=np.float32).reshape(g.shape), g,
                                name="v")}), p)
    return p


def test_the_bomb_is_refused_fast_and_small():
    t0 = time.process_time()
    with pytest.raises(YAMLInputError, match="alias bomb"):
        load_yaml(BOMB, source="bomb.yaml")
    assert time.process_time() - t0 < 5  # a generous CPU bound: expanding would take minutes
    assert len(BOMB) < 400


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_render_refuses_hostile_scene_yaml(case, tmp_path, volume, capsys):
    text, words = HOSTILE[case]
    scene = tmp_path / f"{case}.yaml"
    scene.write_text(text)
    out = tmp_path / "out.png"
    rc, err = run_cli(capsys, "render", scene, volume, "--out", out)
    assert_refused(rc, err, str(scene), *words)
    assert not out.exists() and not leftovers(tmp_path)


def test_plain_yaml_still_means_what_it_says():
    d = load_yaml("a: 1e-3\nb: 2018-06-01\nbase: &b {x: 1}\nc: {<<: *b, y: 2}\nd: !!str 5\n"
                  "e: [*b, *b]\n")
    assert d == {"a": 1e-3, "b": "2018-06-01", "base": {"x": 1}, "c": {"x": 1, "y": 2},
                 "d": "5", "e": [{"x": 1}, {"x": 1}]}
    assert load_yaml("") is None


def test_set_values_go_through_the_same_loader():
    s = Scene.from_dict({"fields": ["v"], "transfer": {"v": {"range": [0, 1]}}})
    with pytest.raises(SceneError, match=r"override render.step='!!binary aGk=': line 1.*binary"):
        s.with_overrides({"render.step": "!!binary aGk="})
    assert s.with_overrides({"render.step": "2.5e-1"}).render["step"] == 0.25


def test_workflow_config_refuses_hostile_yaml(tmp_path, capsys):
    for case in ("bomb", "duplicate", "binary"):
        cfg = tmp_path / f"{case}.yaml"
        text = HOSTILE[case][0].replace(SCENE, "name: x\n")
        cfg.write_text(text)
        rc, err = run_cli(capsys, "workflow", "check", cfg)
        assert_refused(rc, err, str(cfg), "line", "expected")


def test_workflow_config_scene_file_is_read_safely(tmp_path):
    from volpipe.workflow.config import ConfigError, read_yaml
    p = tmp_path / "s.yaml"
    p.write_text(HOSTILE["duplicate"][0])
    with pytest.raises(ConfigError, match=r"s\.yaml: line 4.*duplicate key 'render'"):
        read_yaml(p, what="scene file")


def test_sweep_config_refuses_hostile_yaml(tmp_path):
    from volpipe.sweep import SweepError, load_sweep
    p = tmp_path / "sweep.yaml"
    p.write_text("scene: a.yaml\n" + BOMB)
    with pytest.raises(SweepError, match=r"sweep\.yaml: line \d+, column \d+: alias \*\w"):
        load_sweep(p)


def test_explorer_load_refuses_hostile_yaml(volume):
    pytest.importorskip("starlette")
    import urllib.error
    import urllib.request

    from volpipe.explore.app import Explorer, ExplorerServer
    with ExplorerServer(Explorer(volume.parent)) as srv:
        for case in ("bomb", "recursive", "duplicate", "binary"):
            req = urllib.request.Request(
                srv.url + "api/load", data=json.dumps({"yaml": HOSTILE[case][0]}).encode(),
                headers={"Content-Type": "application/json",
                         "Authorization": f"token {srv.token}"})
            with pytest.raises(urllib.error.HTTPError) as exc:
                urllib.request.urlopen(req, timeout=60)
            assert exc.value.code == 400
            msg = json.loads(exc.value.read())["error"]
            assert msg.startswith("uploaded scene: line") and "expected" in msg, msg


def test_snakemake_parsed_config_is_reread_safely(tmp_path):
    """Snakemake parses --configfile itself (keeping the last of two keys); load_config
    rereads the files with the safe loader so the duplicate still stops the run."""
    from volpipe.workflow.config import ConfigError, load_config
    p = tmp_path / "c.yaml"
    p.write_text("name: a\nname: b\n")
    with pytest.raises(ConfigError, match=r"c\.yaml: line 2, column 1: duplicate key 'name'"):
        load_config({"name": "b"}, configfiles=[p])
