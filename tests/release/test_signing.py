"""Authenticity (issue 12 §2): `iswhm tables --sign-key` writes a detached Ed25519 signature over the certificate;
`iswhm verify --tables DIR --trust-key PUB` needs one that verifies. Keys are made here with `cryptography`
(the oracle: its own verify on the bytes in DIR)."""
from __future__ import annotations

import shutil
import sys

import pytest

from iswhm_dsl.cli import main
from release_helpers import GEN, codes, edit_cert, verify_tables

crypto = pytest.importorskip("cryptography")
from cryptography.hazmat.primitives import serialization  # noqa: E402
from cryptography.hazmat.primitives.asymmetric import ed25519  # noqa: E402


def keypair(path, name):
    key = ed25519.Ed25519PrivateKey.generate()
    priv = path / f"{name}.pem"
    pub = path / f"{name}.pub.pem"
    priv.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                       serialization.NoEncryption()))
    pub.write_bytes(key.public_key().public_bytes(serialization.Encoding.PEM,
                                                  serialization.PublicFormat.SubjectPublicKeyInfo))
    return priv, pub, key.public_key()


@pytest.fixture(scope="module")
def signed(tmp_path_factory, generated):
    spec, _ = generated
    root = tmp_path_factory.mktemp("signed")
    priv, pub, public = keypair(root, "ci")
    out = root / "tables"
    assert main(["tables", str(spec), *GEN, "-o", str(out), "--sign-key", str(priv)]) == 0
    return spec, out, pub, public, root


@pytest.fixture
def signed_copy(signed, tmp_path):
    spec, out, pub, public, root = signed
    d = tmp_path / "tables"
    shutil.copytree(out, d)
    return spec, d, pub, public, root


def test_signature_verifies_independently(signed):
    spec, out, pub, public, _ = signed
    sig = out / "pump.cert.json.sig"
    assert sig.is_file()
    from iswhm_dsl.release import signing
    public.verify(signing.signature_bytes(sig.read_text()), (out / "pump.cert.json").read_bytes())


def test_trusted_signature_passes(signed_copy, capsys):
    spec, d, pub, _, _ = signed_copy
    status, found = verify_tables(spec, d, capsys, "--trust-key", str(pub))
    assert status == 0, found
    assert codes(found) == {"ISW700"}


def test_signed_release_passes_without_trust_key(signed_copy, capsys):
    spec, d, pub, _, _ = signed_copy
    status, found = verify_tables(spec, d, capsys)
    assert status == 0, found


def test_missing_signature_fails(copy, signed, capsys):
    spec, d = copy
    pub = signed[2]
    status, found = verify_tables(spec, d, capsys, "--trust-key", str(pub))
    assert status == 1
    assert "ISW713" in codes(found)


def test_wrong_key_fails(signed_copy, capsys):
    spec, d, _, _, root = signed_copy
    _, other, _ = keypair(root, "other")
    status, found = verify_tables(spec, d, capsys, "--trust-key", str(other))
    assert status == 1
    assert "ISW713" in codes(found)


def test_rehashed_certificate_breaks_the_signature(signed_copy, capsys):
    spec, d, pub, _, _ = signed_copy
    edit_cert(d, lambda doc: doc["sizes"].__setitem__("ram_bytes", 1))
    status, found = verify_tables(spec, d, capsys, "--trust-key", str(pub))
    assert status == 1
    assert "ISW713" in codes(found)


def test_garbled_signature_fails(signed_copy, capsys):
    spec, d, pub, _, _ = signed_copy
    (d / "pump.cert.json.sig").write_text("not a signature\n")
    status, found = verify_tables(spec, d, capsys, "--trust-key", str(pub))
    assert status == 1
    assert "ISW713" in codes(found)


def test_bad_key_files_are_usage_errors(generated, copy, tmp_path, capsys):
    spec, d = copy
    junk = tmp_path / "junk.pem"
    junk.write_text("-----BEGIN PRIVATE KEY-----\nnope\n-----END PRIVATE KEY-----\n")
    assert main(["tables", str(spec), *GEN, "-o", str(tmp_path / "o"), "--sign-key", str(junk)]) == 2
    assert "E530" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    assert main(["verify", str(spec), "--tables", str(d), "--trust-key", str(junk)]) == 2
    assert "E530" in capsys.readouterr().err
    assert main(["verify", str(spec), "--tables", str(d), "--trust-key", str(tmp_path / "absent.pem")]) == 2
    assert "E530" in capsys.readouterr().err or "E001" in capsys.readouterr().err
    assert main(["verify", str(spec), "--trust-key", str(junk)]) == 2


def test_without_cryptography_says_how_to_install(copy, tmp_path, monkeypatch, capsys):
    spec, d = copy
    for name in [m for m in sys.modules if m == "cryptography" or m.startswith("cryptography.")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "cryptography", None)
    key = tmp_path / "k.pem"
    key.write_text("x")
    assert main(["verify", str(spec), "--tables", str(d), "--trust-key", str(key)]) == 2
    err = capsys.readouterr().err
    assert "E531" in err and "iswhm[sign]" in err
    assert main(["tables", str(spec), *GEN, "-o", str(tmp_path / "o"), "--sign-key", str(key)]) == 2
    assert "iswhm[sign]" in capsys.readouterr().err
