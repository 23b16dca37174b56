"""The bundled weights match their manifest (a re-shipped checkpoint must say what it is)."""
import hashlib
import json
from pathlib import Path

import depthfill

MODELS = Path(depthfill.__file__).resolve().parent / "assets" / "models"
REPO = Path(__file__).resolve().parents[2]


def test_every_bundled_checkpoint_is_in_the_manifest_with_its_hash():
    manifest = json.loads((MODELS / "MANIFEST.json").read_text())
    files = sorted(p.name for p in MODELS.glob("*.pt"))
    assert sorted(manifest) == files
    for name, entry in manifest.items():
        data = (MODELS / name).read_bytes()
        assert len(data) == entry["bytes"], name
        assert hashlib.sha256(data).hexdigest() == entry["sha256"], name
        for cfg in entry["configs"]:
            assert (REPO / cfg).is_file(), cfg
        assert entry["attribution"] and (REPO / entry["card"]).is_file()


def test_every_bundled_onnx_graph_is_listed_with_its_checkpoint_and_hash():
    manifest = json.loads((MODELS / "MANIFEST.json").read_text())
    listed = {e["onnx"]["file"]: e["onnx"] for e in manifest.values() if "onnx" in e}
    assert sorted(listed) == sorted(p.name for p in MODELS.glob("*.onnx"))
    for name, entry in listed.items():
        data = (MODELS / name).read_bytes()
        assert len(data) == entry["bytes"] and hashlib.sha256(data).hexdigest() == entry["sha256"], name
