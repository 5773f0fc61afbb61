"""`pcaif data fetch`: the real download code against a local HTTP server serving archives made here."""

import http.server
import io
import os
import socket
import subprocess
import sys
import threading
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from pcaif_apps import fetch
from pcaif_apps.cli import main
from pcaif_model import data

from conftest import MODELS

LETTERS = "abc"
PER_LETTER = 3


def uci_mat_bytes(per_letter=PER_LETTER, letters=LETTERS) -> bytes:
    """A small file in the UCI download's layout: mixout cell of (3, L) arrays, consts.charlabels and key."""
    rng = np.random.default_rng(0)
    labels = np.repeat(np.arange(1, len(letters) + 1), per_letter)
    cells = np.empty((1, len(labels)), dtype=object)
    for i in range(len(labels)):
        cells[0, i] = np.hstack([rng.normal(size=(3, 80 + 5 * i)), np.zeros((3, 10))])
    key = np.empty((1, len(letters)), dtype=object)
    key[0, :] = list(letters)
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"mixout": cells, "consts": {"charlabels": labels[None, :].astype(float), "key": key}})
    return buf.getvalue()


def zip_bytes(members: dict) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, content in members.items():
            zf.writestr(name, content)
    return buf.getvalue()


GOOD = zip_bytes({"mixoutALL_shifted.mat": uci_mat_bytes(), "trajectories.names": b"Character Trajectories\n"})
ROUTES = {
    "/good.zip": GOOD,
    "/nested.zip": zip_bytes({"character+trajectories/mixoutALL_shifted.mat": uci_mat_bytes(1)}),
    "/corrupt.zip": b"PK\x03\x04" + bytes(range(256)) * 8,
    "/no-member.zip": zip_bytes({"trajectories.names": b"names only\n"}),
    "/not-matlab.zip": zip_bytes({"mixoutALL_shifted.mat": b"this is no MATLAB file\n" * 20}),
}


class Handler(http.server.BaseHTTPRequestHandler):
    def do_GET(self):
        if self.path == "/truncated.zip":  # announces the whole archive, sends half, closes
            self.send_response(200)
            self.send_header("Content-Length", str(len(GOOD)))
            self.end_headers()
            self.wfile.write(GOOD[: len(GOOD) // 2])
            self.close_connection = True
        elif self.path == "/slow.zip":
            time.sleep(1.0)
            self.send_error(500)
        elif self.path == "/error.zip":
            self.send_error(500, "Internal Server Error")
        elif self.path in ROUTES:
            body = ROUTES[self.path]
            self.send_response(200)
            self.send_header("Content-Type", "application/zip")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)
        else:
            self.send_error(404, "Not Found")

    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def server():
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    srv.daemon_threads = True
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{srv.server_address[1]}"
    srv.shutdown()
    srv.server_close()


@pytest.fixture
def home(tmp_path, monkeypatch):
    """A user with no data anywhere: HOME, XDG_CACHE_HOME, working directory and the clone's folder in tmp_path."""
    for d in ("home", "xdg", "work", "clone/src", "clone/scripts"):
        (tmp_path / d).mkdir(parents=True)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv(data.DATA_ENV, raising=False)
    monkeypatch.chdir(tmp_path / "work")
    monkeypatch.setattr(data, "repo_root", lambda: tmp_path / "clone")  # no ../shared/ beside the clone
    return tmp_path


def cli(capsys, *args):
    rc = main(["data", *[str(a) for a in args]])
    out, err = capsys.readouterr()
    return rc, out, err


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


def test_fetch_installs_the_file_where_every_data_default_finds_it(server, home, capsys):
    rc = main(["infer", "--visual", str(MODELS / "visual_abc.npz"), "--n-train", "1", "--n-test", "2"])
    assert rc == 2 and "run: pcaif data fetch" in capsys.readouterr().err

    rc, out, err = cli(capsys, "fetch", "--url", f"{server}/good.zip", "--quiet")
    target = home / "xdg" / "pcaif" / "mixoutALL_shifted.mat"
    assert rc == 0, err
    assert f"{target}: installed from {server}/good.zip (9 trajectories of 3 letters)" in out
    assert f"archive {len(GOOD)} bytes" in out and "not checked" in out and "note:" not in out
    assert listing(target.parent) == ["mixoutALL_shifted.mat"]
    umask = os.umask(0o022)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # an ordinary file, not a private temporary one
    assert data.resolve_data_path() == target
    ds = data.load_character_trajectories()
    assert ds.layout == "uci" and ds.path == target and "".join(ds.alphabet) == LETTERS

    rc = main(["infer", "--visual", str(MODELS / "visual_abc.npz"), "--n-train", "1", "--n-test", "2"])
    assert rc == 0 and "of 6 test trajectories, letters abc" in capsys.readouterr().out

    rc, out, err = cli(capsys, "fetch", "--url", f"{server}/good.zip", "--quiet")
    assert rc == 0 and out.strip() == f"{target}: already present (9 trajectories of 3 letters); --force downloads it again"

    rc, out, err = cli(capsys, "where")
    assert rc == 0 and f"default data file: {target}" in out and f"[x] {target}" in out


def test_checksum_is_checked_and_printed(server, home, capsys):
    import hashlib

    digest = hashlib.sha256(GOOD).hexdigest()
    rc, out, err = cli(capsys, "fetch", "--url", f"{server}/good.zip", "--out", home / "d", "--sha256", "ab" * 32,
                       "--quiet")
    assert rc == 2 and out == ""
    assert err.strip() == (f"pcaif data fetch: error: {server}/good.zip: the archive's SHA-256 is {digest} "
                           f"({len(GOOD)} bytes), expected {'ab' * 32}; nothing installed")
    assert not (home / "d").exists()
    rc, out, err = cli(capsys, "fetch", "--url", f"{server}/good.zip", "--out", home / "d", "--sha256", digest.upper())
    assert rc == 0 and f"SHA-256 {digest} (matches the expected value)" in out
    target = home / "d" / "mixoutALL_shifted.mat"
    assert f"note: the --data default does not find it; pass --data {target} or set PCAIF_DATA={target}" in out
    assert "good.zip: 100%" in err  # the progress bar, without --quiet
    with pytest.raises(SystemExit, match="2"):
        cli(capsys, "fetch", "--sha256", "xyz")
    assert "argument --sha256: a SHA-256 is 64 hexadecimal digits" in capsys.readouterr().err


# Named by route alone: savemat stamps the time into GOOD, so its length can differ by a byte
# between pytest-xdist workers, and the workers must collect the same test ids.
@pytest.mark.parametrize("route, message", [
    pytest.param("truncated.zip", f"truncated download, {len(GOOD) // 2} of {len(GOOD)} bytes (Content-Length)", id="truncated.zip"),
    pytest.param("missing.zip", "HTTP 404 Not Found", id="missing.zip"),
    pytest.param("error.zip", "HTTP 500 Internal Server Error", id="error.zip"),
    pytest.param("corrupt.zip", "not a readable zip archive (BadZipFile", id="corrupt.zip"),
    pytest.param("no-member.zip", "the archive has no mixoutALL_shifted.mat (it holds: trajectories.names)", id="no-member.zip"),
    pytest.param("not-matlab.zip", "member mixoutALL_shifted.mat as a MATLAB file", id="not-matlab.zip"),
])
def test_failures_are_one_line_and_leave_nothing(server, home, capsys, route, message):
    out_dir = home / "new" / "folder"
    rc, out, err = cli(capsys, "fetch", "--url", f"{server}/{route}", "--out", out_dir, "--quiet")
    assert rc == 2 and out == ""
    assert err.startswith("pcaif data fetch: error: ") and message in err and err.count("\n") == 1, err
    assert f"{server}/{route}" in err
    assert not (home / "new").exists()  # not even the folders it made


def test_no_server_and_timeout(server, home, capsys):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rc, out, err = cli(capsys, "fetch", "--url", f"http://127.0.0.1:{port}/x.zip", "--out", home / "d")
    assert rc == 2 and "cannot reach" in err and "Connection refused" in err and "offline?" in err
    t0 = time.perf_counter()
    rc, out, err = cli(capsys, "fetch", "--url", f"{server}/slow.zip", "--out", home / "d", "--timeout", "0.2")
    assert rc == 2 and "timed out" in err and time.perf_counter() - t0 < 0.9
    assert not (home / "d").exists()
    with pytest.raises(SystemExit, match="2"):
        cli(capsys, "fetch", "--timeout", "0")
    assert "argument --timeout: a number of seconds > 0, got '0'" in capsys.readouterr().err


def test_a_good_file_survives_a_failed_force(server, home, capsys):
    target = home / "d" / "mixoutALL_shifted.mat"
    assert cli(capsys, "fetch", "--url", f"{server}/good.zip", "--out", home / "d", "--quiet")[0] == 0
    before, mtime = target.read_bytes(), target.stat().st_mtime_ns
    for route in ("truncated.zip", "corrupt.zip", "not-matlab.zip"):
        rc, out, err = cli(capsys, "fetch", "--url", f"{server}/{route}", "--out", home / "d", "--force", "--quiet")
        assert rc == 2 and "error:" in err
        assert target.read_bytes() == before and target.stat().st_mtime_ns == mtime
        assert listing(home / "d") == ["mixoutALL_shifted.mat"]
    rc, out, err = cli(capsys, "fetch", "--url", f"{server}/nested.zip", "--out", home / "d", "--force", "--quiet")
    assert rc == 0 and "(3 trajectories of 3 letters)" in out  # the member is found in a folder of the archive too
    assert listing(home / "d") == ["mixoutALL_shifted.mat"]


def test_target_is_pcaif_data_when_set_and_another_file_is_not_overwritten(server, home, capsys, monkeypatch):
    own = home / "mine.mat"
    own.write_bytes(b"my notes, not a data set")
    monkeypatch.setenv(data.DATA_ENV, str(own))
    rc, out, err = cli(capsys, "fetch", "--url", f"{server}/good.zip")
    assert rc == 2 and f"{own} exists but is not the data set" in err and "--force replaces it" in err
    assert own.read_bytes() == b"my notes, not a data set"
    rc, out, err = cli(capsys, "fetch", "--url", f"{server}/good.zip", "--force", "--quiet")
    assert rc == 0 and data.resolve_data_path() == own and data.load_character_trajectories().layout == "uci"


def test_the_official_address_is_pinned_and_must_hold_the_full_data_set(home, tmp_path):
    assert fetch.OFFICIAL_URL == "https://archive.ics.uci.edu/static/public/175/character+trajectories.zip"
    assert fetch.expectations(fetch.OFFICIAL_URL) == (fetch.OFFICIAL_SHA256, (2858, 20))
    assert fetch.expectations(fetch.OFFICIAL_URL, "AB" * 32) == ("ab" * 32, (2858, 20))
    assert fetch.expectations("http://mirror/x.zip") == (None, None)
    small = tmp_path / "small.mat"
    small.write_bytes(uci_mat_bytes())
    with pytest.raises(fetch.FetchError, match="has 9 trajectories of 3 letters, expected 2858 of 20"):
        fetch.check_dataset(small, fetch.OFFICIAL_COUNTS)
    # a small file already at the default target is not taken for the official data set
    target = data.user_cache_file()
    target.parent.mkdir(parents=True)
    target.write_bytes(small.read_bytes())
    with pytest.raises(fetch.FetchError, match="exists but is not the data set"):
        fetch.fetch(target, progress=False)


def test_the_installed_command_reports_offline_in_one_line(tmp_path):
    exe = Path(sys.executable).parent / "pcaif"
    env = dict(os.environ, HOME=str(tmp_path), XDG_CACHE_HOME=str(tmp_path / "xdg"))
    env.pop(data.DATA_ENV, None)
    r = subprocess.run([str(exe), "data", "fetch", "--url", "http://nonexistent.invalid/x.zip"],
                       capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith("pcaif data fetch: error: cannot reach http://nonexistent.invalid/x.zip")
    assert r.stderr.count("\n") == 1 and listing(tmp_path) == []
