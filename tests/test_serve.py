"""``cosim view``'s server as a web viewer's remote-file source reads it: Range requests answered
with the right bytes, CORS and private-network preflights, nothing served but the files named; and
the command's answers to bad input. The page itself is opened in tests/test_viewer.py."""

from __future__ import annotations

import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cosim.platoon.review.serve import Served, byte_range, viewer_url


def test_a_range_header_names_the_bytes_a_viewer_reads():
    assert byte_range(None, 100) is None
    assert byte_range("bytes=0-9", 100) == (0, 9)
    assert byte_range("bytes=90-", 100) == (90, 99)
    assert byte_range("bytes=-10", 100) == (90, 99)
    assert byte_range("bytes=95-200", 100) == (95, 99)  # past the end: up to the end
    assert byte_range("bytes=0-1,5-6", 100) is None  # several ranges: the whole file
    for bad in ("bytes=100-", "bytes=5-2", "bytes=-0"):
        with pytest.raises(ValueError):
            byte_range(bad, 100)


@given(size=st.integers(1, 10_000), a=st.integers(0, 20_000), n=st.integers(0, 20_000))
def test_every_satisfiable_range_lies_inside_the_file(size, a, n):
    try:
        span = byte_range(f"bytes={a}-{a + n}", size)
    except ValueError:
        assert a >= size
        return
    assert span is not None and 0 <= span[0] <= span[1] < size and span[0] == a


def _get(url: str, **headers: str):
    req = urllib.request.Request(url, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, dict(r.headers), r.read()
    except urllib.error.HTTPError as e:
        return e.code, dict(e.headers), e.read()


@pytest.fixture
def served(tmp_path):
    log = tmp_path / "run.mcap"
    log.write_bytes(bytes(range(256)) * 40)
    (tmp_path / "secret.txt").write_text("not served")
    with Served() as s:
        yield s.files({"run.mcap": log}), log.read_bytes()


def test_the_log_is_served_by_ranges_with_cors(served):
    base, data = served
    status, headers, body = _get(f"{base}/run.mcap", Range="bytes=1000-1099", Origin="https://app.foxglove.dev")
    assert status == 206 and body == data[1000:1100]
    assert headers["Content-Range"] == f"bytes 1000-1099/{len(data)}"
    assert headers["Access-Control-Allow-Origin"] == "*" and "Content-Range" in headers["Access-Control-Expose-Headers"]
    status, headers, body = _get(f"{base}/run.mcap")
    assert status == 200 and body == data and headers["Accept-Ranges"] == "bytes"
    status, headers, _ = _get(f"{base}/run.mcap", Range=f"bytes={len(data)}-")
    assert status == 416 and headers["Content-Range"] == f"bytes */{len(data)}"


def test_a_preflight_from_a_public_page_to_loopback_is_allowed(served):
    base, _ = served
    req = urllib.request.Request(
        f"{base}/run.mcap",
        method="OPTIONS",
        headers={"Origin": "https://app.foxglove.dev", "Access-Control-Request-Private-Network": "true"},
    )
    with urllib.request.urlopen(req, timeout=10) as r:
        assert r.status == 204 and r.headers["Access-Control-Allow-Private-Network"] == "true"
        assert "range" in r.headers["Access-Control-Allow-Headers"]


@pytest.mark.parametrize("path", ["secret.txt", "", "../secret.txt", "run.mcap/../secret.txt", "%2e%2e/secret.txt"])
def test_nothing_but_the_named_files_is_served(served, path):
    base, _ = served
    assert _get(f"{base}/{path}")[0] == 404


def test_the_viewer_url_opens_the_log_with_its_layout_at_a_time():
    url = viewer_url("http://127.0.0.1:1/", "http://127.0.0.1:2/a b.mcap", "http://127.0.0.1:2/a.layout.json", 20)
    assert url == (
        "http://127.0.0.1:1/?ds=remote-file&ds.url=http://127.0.0.1:2/a%20b.mcap"
        "&layoutUrl=http://127.0.0.1:2/a.layout.json&time=20"
    )


def _view(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "cosim.platoon.cli", "view", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60)


def test_cosim_view_refuses_what_is_not_a_log_or_not_a_viewer(tmp_path: Path):
    bad = tmp_path / "notes.mcap"
    bad.write_text("not an MCAP file")
    p = _view(str(bad))
    assert p.returncode == 2 and str(bad) in p.stderr and "Traceback" not in p.stderr
    p = _view(str(tmp_path / "missing.mcap"))
    assert p.returncode == 2 and "missing.mcap" in p.stderr


def test_cosim_view_refuses_a_folder_that_is_not_a_viewer_s_build(tmp_path: Path):
    run = [sys.executable, "-m", "cosim.platoon.cli", "run", "--set", "run.t_stop=0.01", "-o", "r.mcap", "--quiet"]
    subprocess.run(run, cwd=tmp_path, check=True, capture_output=True, timeout=300)
    p = _view(str(tmp_path / "r.mcap"), "--viewer", str(tmp_path))
    assert p.returncode == 2 and "not a web viewer's build (no index.html" in p.stderr, p.stderr
