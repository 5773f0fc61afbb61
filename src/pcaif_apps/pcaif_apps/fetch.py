"""``pcaif data fetch`` and ``pcaif data where``: the UCI Character Trajectories archive, downloaded,
checked and installed where every ``--data`` default finds it (registered into ``pcaif`` through
the ``pcaif.commands`` entry point group, ``data = pcaif_apps.fetch:register_commands``).

    pcaif data fetch [--out DIR] [--url URL] [--sha256 HEX] [--timeout S] [--force] [--quiet]
    pcaif data where

The target is DIR/mixoutALL_shifted.mat with ``--out DIR``, else the file $PCAIF_DATA names, else
the user cache (``data.user_cache_file()``: $XDG_CACHE_HOME/pcaif, else ~/.cache/pcaif).

Nothing is half-written: the archive is streamed (standard-library HTTP) into a temporary file
beside the target, its length checked against Content-Length and its SHA-256 against the pin (or
``--sha256``), the member extracted to a second temporary file, fsynced and loaded as a UCI-layout
data set, and only then moved into place with ``os.replace``. On any failure every temporary file
is removed, a file already in place is left as it was, and the command prints one line
``pcaif data fetch: error: ...`` and exits with 2.
"""

from __future__ import annotations

import argparse
import hashlib
import http.client
import os
import secrets
import shutil
import sys
import urllib.error
import urllib.parse
import urllib.request
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import IO

from tqdm import tqdm

from pcaif_model.data import (
    DATA_ENV,
    DATA_FILE,
    DataError,
    default_data_candidates,
    load_character_trajectories,
    resolve_data_path,
    user_cache_file,
)

__all__ = ["OFFICIAL_URL", "OFFICIAL_SHA256", "OFFICIAL_COUNTS", "FetchError", "FetchResult", "default_target",
           "expectations", "check_dataset", "fetch", "register_commands"]

OFFICIAL_URL = "https://archive.ics.uci.edu/static/public/175/character+trajectories.zip"
# SHA-256 of the archive at OFFICIAL_URL (7,915,950 bytes). UCI publishes no checksum; this is the
# value recorded independently by several projects that downloaded it (see README, "The data set").
OFFICIAL_SHA256 = "5d2db017ef0d8cf0e65ed060c9e90399f78eb9f1e3cb63e22ca8c3ef4ba67d52"
OFFICIAL_COUNTS = (2858, 20)  # trajectories, letters of mixoutALL_shifted.mat
CHUNK = 1 << 16


class FetchError(Exception):
    """A download, check or install step failed; the message is one line naming the URL or file."""


@dataclass
class FetchResult:
    path: Path
    status: str  # "fetched" or "present"
    trajectories: int
    letters: int
    sha256: str = ""
    size: int = 0
    checked: bool = False  # the archive's SHA-256 was compared with an expected value


def default_target(out: str | os.PathLike[str] | None = None) -> Path:
    """DIR/mixoutALL_shifted.mat, else $PCAIF_DATA (a file path), else the user cache."""
    if out:
        return Path(out) / DATA_FILE
    env = os.environ.get(DATA_ENV)
    return Path(env) if env else user_cache_file()


def expectations(url: str, sha256: str | None = None) -> tuple[str | None, tuple[int, int] | None]:
    """(expected archive SHA-256, expected (trajectories, letters)): the pin and the full data set for
    the official address; for another address only what ``sha256`` says (a UCI-layout file of any size)."""
    official = url == OFFICIAL_URL
    digest = sha256.lower() if sha256 else (OFFICIAL_SHA256 if official else None)
    return digest, (OFFICIAL_COUNTS if official else None)


def check_dataset(path: Path, counts: tuple[int, int] | None = None, label: str | None = None) -> tuple[int, int]:
    """(trajectories, letters) of a UCI-layout file; FetchError naming ``label`` (default: the path) otherwise."""
    label = label or str(path)
    try:
        ds = load_character_trajectories(path)
    except DataError as exc:
        raise FetchError(str(exc).replace(str(path), label).replace("\n", " ")) from None
    found = (len(ds.raw), len(ds.alphabet))
    if ds.layout != "uci":
        raise FetchError(f"{label} is the {ds.layout} layout, not the UCI download's (mixout, consts)")
    if counts is not None and found != tuple(counts):
        raise FetchError(f"{label} has {found[0]} trajectories of {found[1]} letters, expected {counts[0]} of {counts[1]}")
    return found


def _download(url: str, out: IO[bytes], timeout: float, progress: bool) -> tuple[str, int]:
    """Stream ``url`` into the open file ``out``; (SHA-256, bytes). Truncation is an error."""
    req = urllib.request.Request(url, headers={"User-Agent": "pcaif-data-fetch (Python urllib)"})
    try:
        resp = urllib.request.urlopen(req, timeout=timeout)
    except urllib.error.HTTPError as exc:
        raise FetchError(f"{url}: HTTP {exc.code} {exc.reason}") from None
    except urllib.error.URLError as exc:
        raise FetchError(f"cannot reach {url}: {exc.reason} (offline? nothing was written)") from None
    except (OSError, http.client.HTTPException) as exc:
        raise FetchError(f"cannot reach {url}: {type(exc).__name__}: {exc}") from None
    digest, size = hashlib.sha256(), 0
    with resp:
        header = resp.headers.get("Content-Length", "")
        total = int(header) if header.strip().isdigit() else None
        with tqdm(total=total, unit="B", unit_scale=True, unit_divisor=1024, desc=PurePosixPath(urllib.parse.urlsplit(url).path).name or url,
                  disable=not progress, file=sys.stderr) as bar:
            while True:
                try:
                    chunk = resp.read(CHUNK)
                except (OSError, http.client.HTTPException) as exc:
                    raise FetchError(f"{url}: download broken off after {size} bytes ({type(exc).__name__}: {exc})") from None
                if not chunk:
                    break
                out.write(chunk)
                digest.update(chunk)
                size += len(chunk)
                bar.update(len(chunk))
    if total is not None and size != total:
        raise FetchError(f"{url}: truncated download, {size} of {total} bytes (Content-Length)")
    return digest.hexdigest(), size


def _extract(archive: Path, url: str, dest: Path) -> None:
    """Copy the archive's mixoutALL_shifted.mat (at any folder depth) to ``dest``, fsynced; CRC checked."""
    try:
        with zipfile.ZipFile(archive) as zf:
            members = [i for i in zf.infolist() if not i.is_dir() and PurePosixPath(i.filename).name == DATA_FILE]
            if not members:
                held = ", ".join(zf.namelist()[:8]) or "nothing"
                raise FetchError(f"{url}: the archive has no {DATA_FILE} (it holds: {held})")
            with zf.open(members[0]) as src, open(dest, "wb") as out:
                shutil.copyfileobj(src, out, CHUNK)
                out.flush()
                os.fsync(out.fileno())
    # NotImplementedError: zipfile's answer to a member packed with a compression it cannot read
    except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError) as exc:
        raise FetchError(f"{url}: not a readable zip archive ({type(exc).__name__}: {exc})") from None


def _make_dirs(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; the ones created, deepest first."""
    missing = [p for p in [folder, *folder.parents] if not p.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FetchError(f"cannot create {folder}: {exc.strerror or exc}") from None
    return missing


def fetch(target: str | os.PathLike[str], url: str = OFFICIAL_URL, sha256: str | None = None, timeout: float = 30.0,
          force: bool = False, progress: bool = True, counts: tuple[int, int] | None = None) -> FetchResult:
    """Download ``url``, check it, install its mixoutALL_shifted.mat as ``target`` (see the module doc).

    ``counts`` (trajectories, letters) defaults to what ``expectations(url)`` says."""
    target = Path(target)
    expected, default_counts = expectations(url, sha256)
    counts = default_counts if counts is None else counts
    if target.is_dir():
        raise FetchError(f"{target} is a directory; --out DIR names the folder of the file")
    if target.exists() and not force:
        try:
            n, k = check_dataset(target, counts)
        except FetchError as exc:
            raise FetchError(f"{target} exists but is not the data set ({exc}); --force replaces it") from None
        return FetchResult(target, "present", n, k)
    created = _make_dirs(target.parent)
    temps: list[Path] = []

    def temp(suffix: str) -> Path:  # a new file beside the target, mode 0666 less the umask (as the installed file)
        path = target.parent / f".{target.name}.{secrets.token_hex(6)}{suffix}"
        os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        temps.append(path)
        return path

    done = False
    try:
        archive = temp(".zip.part")
        with open(archive, "wb") as out:
            digest, size = _download(url, out, timeout, progress)
        if expected and digest != expected:
            raise FetchError(f"{url}: the archive's SHA-256 is {digest} ({size} bytes), expected {expected}; "
                             f"nothing installed")
        mat = temp(".mat")
        _extract(archive, url, mat)
        n, k = check_dataset(mat, counts, label=f"{url} member {DATA_FILE}")
        os.replace(mat, target)
        done = True
        try:  # make the rename durable; some file systems cannot fsync a folder
            dir_fd = os.open(target.parent, os.O_RDONLY)
            try:
                os.fsync(dir_fd)
            finally:
                os.close(dir_fd)
        except OSError:
            pass
        return FetchResult(target, "fetched", n, k, digest, size, checked=bool(expected))
    except OSError as exc:  # writing the temporary files or moving into place (disk full, permissions)
        raise FetchError(f"cannot write {target}: {exc.strerror or exc}") from None
    finally:
        for p in temps:
            p.unlink(missing_ok=True)
        if not done:
            for d in created:
                try:
                    d.rmdir()
                except OSError:
                    break


def _hex(text: str) -> str:
    t = text.strip().lower()
    if len(t) != 64 or any(c not in "0123456789abcdef" for c in t):
        raise argparse.ArgumentTypeError(f"a SHA-256 is 64 hexadecimal digits, got {text!r}")
    return t


def _seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"a number of seconds > 0, got {text!r}")
    return v


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="data_command", required=True)
    q = sub.add_parser("fetch", help=f"download the UCI archive, check it, install {DATA_FILE}",
                       description=f"Download the UCI Character Trajectories archive, check its length and SHA-256, "
                       f"and install its {DATA_FILE} atomically where every --data default finds it.")
    q.add_argument("--out", metavar="DIR", help=f"folder for {DATA_FILE} (default: the file ${DATA_ENV} names, "
                   f"else {user_cache_file()})")
    q.add_argument("--url", default=OFFICIAL_URL, help="archive address (default: the UCI repository's; its "
                   "SHA-256 is pinned and the file must hold 2858 trajectories of 20 letters)")
    q.add_argument("--sha256", type=_hex, metavar="HEX", help="expected SHA-256 of the archive (overrides the pin)")
    q.add_argument("--timeout", type=_seconds, default=30.0, help="connect and read timeout in seconds (30)")
    q.add_argument("--force", action="store_true", help="download again even if the file is present")
    q.add_argument("--quiet", action="store_true", help="no progress bar")
    sub.add_parser("where", help="which file the --data default resolves to, and where it is looked for")


def _run_fetch(args: argparse.Namespace) -> int:
    target = default_target(args.out)
    res = fetch(target, args.url, args.sha256, args.timeout, args.force, progress=not args.quiet)
    what = f"{res.trajectories} trajectories of {res.letters} letters"
    if res.status == "present":
        print(f"{target}: already present ({what}); --force downloads it again")
        return 0
    check = "matches the expected value" if res.checked else "not checked: no pin for this address, no --sha256"
    print(f"{target}: installed from {args.url} ({what}); archive {res.size} bytes, SHA-256 {res.sha256} ({check})")
    try:
        found = resolve_data_path()
    except DataError:
        found = None
    if found is None or found.resolve() != target.resolve():
        where = f"resolves to {found} instead" if found else "does not find it"
        print(f"note: the --data default {where}; pass --data {target} or set {DATA_ENV}={target}")
    return 0


def _run_where() -> int:
    env = os.environ.get(DATA_ENV)
    try:
        found = resolve_data_path()
    except DataError:
        found = None
    print(f"default data file: {found if found else 'none found (pcaif data fetch, --data FILE or $' + DATA_ENV + ')'}")
    print(f"${DATA_ENV}: {env if env else 'not set'}")
    print("looked in, in order, when neither --data nor $" + DATA_ENV + " is given:")
    for p in default_data_candidates():
        print(f"  [{'x' if p.is_file() else ' '}] {p}")
    print(f"pcaif data fetch installs into: {default_target()}")
    return 0 if found else 1


def run(args: argparse.Namespace) -> int:
    """Errors are one line on stderr and exit code 2 (Ctrl-C: ``pcaif``'s main says so, exit 130)."""
    try:
        return _run_fetch(args) if args.data_command == "fetch" else _run_where()
    except FetchError as exc:
        print(f"pcaif data {args.data_command}: error: {exc}", file=sys.stderr)
        return 2


def register_commands(register: Callable[..., None]) -> None:
    register("data", "the data set: download it (fetch), show which file is used (where)", add_arguments, run)
