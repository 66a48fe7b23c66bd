"""CMU downloader against a local HTTP server (tests never use the internet)."""

from __future__ import annotations

import http.server
import threading
from pathlib import Path

import pytest

from lfdkit.cli import main
from lfdkit.datasets import cmu_urls, download_cmu
from lfdkit.errors import DownloadError, InvalidArgument


@pytest.fixture()
def server(synth_files, tmp_path):
    root = tmp_path / "www"
    (root / "subjects/77").mkdir(parents=True)
    (root / "subjects/77/77.asf").write_bytes(synth_files["asf"].read_bytes())
    (root / "subjects/77/77_01.amc").write_bytes(synth_files["amc"].read_bytes())
    (root / "subjects/77/77_02.amc").write_text("<html>not found</html>")

    class Handler(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a, **k):
            super().__init__(*a, directory=str(root), **k)

        def log_message(self, *a):
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    t = threading.Thread(target=httpd.serve_forever, daemon=True)
    t.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/subjects"
    httpd.shutdown()
    httpd.server_close()


def test_urls():
    assert cmu_urls("35_1") == [
        ("http://mocap.cs.cmu.edu/subjects/35/35.asf", "35.asf"),
        ("http://mocap.cs.cmu.edu/subjects/35/35_01.amc", "35_01.amc"),
    ]
    with pytest.raises(InvalidArgument, match="35_01"):
        cmu_urls("walk")


def test_download_and_validate(server, tmp_path, synth_files):
    files = download_cmu(["77_01"], tmp_path / "out", base_url=server, progress=False)
    assert [f.name for f in files] == ["77.asf", "77_01.amc"]
    assert files[1].read_bytes() == synth_files["amc"].read_bytes()


def test_download_404_and_invalid(server, tmp_path):
    with pytest.raises(DownloadError, match="HTTP 404"):
        download_cmu(["77_09"], tmp_path / "o", base_url=server, progress=False)
    with pytest.raises(DownloadError, match="not a valid .amc file"):
        download_cmu(["77_02"], tmp_path / "o", base_url=server, progress=False)
    assert not (tmp_path / "o/77_02.amc").exists()  # no partial or invalid file left behind
    assert not list(Path(tmp_path / "o").glob(".part-*"))


def test_download_unreachable(tmp_path):
    with pytest.raises(DownloadError):
        download_cmu(["1_01"], tmp_path, base_url="http://127.0.0.1:9/subjects", progress=False, timeout=2)


def test_cli_data_cmu(server, tmp_path, capsys):
    assert main(["data", "cmu", "77_01", "--dest", str(tmp_path / "c"), "--base-url", server, "--quiet"]) == 0
    assert "77_01.amc" in capsys.readouterr().out
