"""Fetch ASF/AMC trials from the CMU Graphics Lab Motion Capture Database.

The CMU database is free for all uses; acknowledge it as "The data used in this project was obtained
from mocap.cs.cmu.edu. The database was created with funding from NSF EIA-0196217."
Files are validated after download (size, then a full parse); a failure leaves no partial file.
"""

from __future__ import annotations

import os
import re
import tempfile
import urllib.error
import urllib.request
from pathlib import Path

from tqdm import tqdm

from lfdkit.errors import DownloadError, InvalidArgument, LfdError

__all__ = ["download_cmu", "cmu_urls", "CMU_BASE_URL"]

CMU_BASE_URL = "http://mocap.cs.cmu.edu/subjects"
_TRIAL = re.compile(r"^(\d{1,3})_(\d{1,3})$")
_SUBJECT = re.compile(r"^(\d{1,3})$")


def cmu_urls(trial: str, base_url: str = CMU_BASE_URL) -> list[tuple[str, str]]:
    """(url, file name) pairs for a trial ``"35_01"`` (its ASF and AMC) or a subject ``"35"`` (ASF only)."""
    m = _TRIAL.match(trial)
    if m:
        subj = f"{int(m.group(1)):02d}"
        name = f"{subj}_{int(m.group(2)):02d}"
        return [(f"{base_url}/{subj}/{subj}.asf", f"{subj}.asf"), (f"{base_url}/{subj}/{name}.amc", f"{name}.amc")]
    m = _SUBJECT.match(trial)
    if m:
        subj = f"{int(m.group(1)):02d}"
        return [(f"{base_url}/{subj}/{subj}.asf", f"{subj}.asf")]
    raise InvalidArgument(f"CMU trial must look like 35_01 (subject_trial) or 35 (subject), got {trial!r}")


def _fetch(url: str, dest: Path, progress: bool, timeout: float) -> None:
    try:
        with urllib.request.urlopen(url, timeout=timeout) as r:
            total = int(r.headers.get("Content-Length") or 0) or None
            fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=".part-")
            try:
                with (
                    os.fdopen(fd, "wb") as f,
                    tqdm(
                        total=total, unit="B", unit_scale=True, desc=dest.name, disable=not progress, leave=False
                    ) as bar,
                ):
                    while True:
                        chunk = r.read(1 << 16)
                        if not chunk:
                            break
                        f.write(chunk)
                        bar.update(len(chunk))
                size = os.path.getsize(tmp)
                if total is not None and size != total:
                    raise DownloadError(f"{url}: got {size} bytes, expected {total} (connection cut)")
                if size == 0:
                    raise DownloadError(f"{url}: empty response")
                os.replace(tmp, dest)
            except BaseException:
                if os.path.exists(tmp):
                    os.unlink(tmp)
                raise
    except urllib.error.HTTPError as e:
        raise DownloadError(f"{url}: HTTP {e.code} {e.reason}") from None
    except (urllib.error.URLError, OSError) as e:
        if isinstance(e, LfdError):
            raise
        raise DownloadError(f"{url}: {getattr(e, 'reason', e)}") from None


def download_cmu(
    trials: list[str],
    dest: str | Path,
    *,
    base_url: str = CMU_BASE_URL,
    progress: bool = True,
    overwrite: bool = False,
    timeout: float = 30.0,
) -> list[Path]:
    """Download CMU trials into ``dest`` and validate each file by parsing it.

    Returns
    -------
    list of Path: the files written (or already present and valid), ASF files first per subject
    """
    from lfdkit.motion.io.asf_amc import load_amc, parse_asf

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []
    for trial in trials:
        for url, name in cmu_urls(trial, base_url):
            path = dest / name
            if path not in out:
                if overwrite or not path.exists():
                    _fetch(url, path, progress, timeout)
                try:
                    if name.endswith(".asf"):
                        parse_asf(path)
                    else:
                        load_amc(path, dest / (name.split("_")[0] + ".asf"))
                except LfdError as e:
                    path.unlink(missing_ok=True)
                    raise DownloadError(f"{url}: downloaded file is not a valid {path.suffix} file ({e})") from None
                out.append(path)
    return out
