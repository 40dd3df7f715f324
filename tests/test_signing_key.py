"""Signing key files: hex keys, passphrases (MAVProxy's SHA-256), private modes, errors."""

import hashlib
import subprocess
import sys
from pathlib import Path

import pytest

from autopilot.link.signing_key import SigningKeyError, load_signing_key

ROOT = Path(__file__).resolve().parent.parent
HEX = "00112233445566778899aabbccddeeff00112233445566778899AABBCCDDEEFF"


def private(path: Path, text: str) -> Path:
    """A key file as it should be: ``text``, mode 0600."""
    path.write_text(text)
    path.chmod(0o600)
    return path


def test_hex_key(tmp_path):
    p = private(tmp_path / "k", HEX + "\n")
    assert load_signing_key(p) == bytes.fromhex("00112233445566778899aabbccddeeff" * 2)


def test_passphrase_is_sha256(tmp_path):
    p = private(tmp_path / "k", "  correct horse battery staple \n\n")
    assert load_signing_key(p) == hashlib.sha256(b"correct horse battery staple").digest()


@pytest.mark.parametrize("text,words", [("", "empty"), ("a\nb\n", "2 lines"),
                                        ("ab" * 31, "62 digits")])
def test_malformed_key_files(tmp_path, text, words):
    p = private(tmp_path / "k", text)
    with pytest.raises(SigningKeyError, match=words) as exc:
        load_signing_key(p)
    assert str(p) in str(exc.value)


def test_missing_key_file(tmp_path):
    with pytest.raises(SigningKeyError, match="no such signing key file"):
        load_signing_key(tmp_path / "missing")


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o620, 0o602, 0o666])
def test_key_file_open_to_group_or_others_is_refused(tmp_path, mode):
    p = private(tmp_path / "x.key", "correct horse battery staple\n")
    p.chmod(mode)
    with pytest.raises(SigningKeyError) as exc:
        load_signing_key(p)
    text = str(exc.value)
    assert f"Permissions {mode:04o} for '{p}' are too open" in text
    assert f"chmod 600 '{p}'" in text


@pytest.mark.parametrize("mode", [0o600, 0o400, 0o700])
def test_key_file_private_to_its_owner_is_accepted(tmp_path, mode):
    p = private(tmp_path / "x.key", "correct horse battery staple\n")
    p.chmod(mode)
    assert load_signing_key(p) == hashlib.sha256(b"correct horse battery staple").digest()


@pytest.mark.parametrize("command", [["autopilot.cli"], ["gcs.cli.main", "download"]])
def test_vehicle_and_gcs_refuse_an_open_key_file_in_one_line(tmp_path, command):
    p = tmp_path / "x.key"
    p.write_text("correct horse battery staple\n")
    p.chmod(0o644)
    res = subprocess.run([sys.executable, "-m", *command, "--signing-key-file", str(p)],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    assert f"Permissions 0644 for '{p}' are too open" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
