"""Detached Ed25519 signatures over a release's certificate (``iswhm tables --sign-key``,
``iswhm verify --tables DIR --trust-key``).

The certificate holds the sha256 of every shipped file, so a signature over its bytes covers the whole
release. The signature file ``<model>.cert.json.sig`` is text::

    iswhm-sig/1 ed25519
    key-sha256 <sha256 of the raw 32-byte public key>
    <base64 of the 64-byte signature>

Ed25519 signatures are deterministic: same key and certificate, same file. The ``cryptography`` package
is an optional extra (``pip install 'iswhm[sign]'``); without it both options are refused (E531).
"""
from __future__ import annotations

import base64
import binascii
import hashlib

from iswhm_dsl.errors import IswhmError, Span

FORMAT = "iswhm-sig/1 ed25519"
SUFFIX = ".sig"
MAX_KEY_BYTES = 64 * 1024


def _crypto():
    try:
        from cryptography.hazmat.primitives import serialization
        from cryptography.hazmat.primitives.asymmetric import ed25519
    except ImportError:
        raise IswhmError.at("E531", "signing and signature checks need the cryptography package",
                            hint="pip install 'iswhm[sign]'") from None
    return serialization, ed25519


def _pem(path: str, what: str) -> bytes:
    from iswhm_dsl.io import read_bytes

    try:
        return read_bytes(path, MAX_KEY_BYTES)
    except IswhmError as exc:
        raise IswhmError.at("E530", f"{what}: {exc.diagnostics[0].message}", Span(str(path))) from None


def load_private_key(path: str):
    """The Ed25519 private key in the PEM file ``path`` (unencrypted), else E530 / E531."""
    serialization, ed25519 = _crypto()
    data = _pem(path, "--sign-key")
    try:
        key = serialization.load_pem_private_key(data, password=None)
    except (ValueError, TypeError) as exc:
        raise IswhmError.at("E530", f"--sign-key: not an unencrypted PEM private key ({exc})", Span(str(path)),
                            "make one with `openssl genpkey -algorithm ed25519 -out key.pem`") from None
    except Exception as exc:        # cryptography raises its own UnsupportedAlgorithm
        raise IswhmError.at("E530", f"--sign-key: cannot load the key ({type(exc).__name__})", Span(str(path))) from None
    if not isinstance(key, ed25519.Ed25519PrivateKey):
        raise IswhmError.at("E530", f"--sign-key: a {type(key).__name__}, not an Ed25519 key", Span(str(path)))
    return key


def load_public_key(path: str):
    """The Ed25519 public key in the PEM file ``path`` (a private key is refused), else E530 / E531."""
    serialization, ed25519 = _crypto()
    data = _pem(path, "--trust-key")
    try:
        key = serialization.load_pem_public_key(data)
    except (ValueError, TypeError) as exc:
        raise IswhmError.at("E530", f"--trust-key: not a PEM public key ({exc})", Span(str(path)),
                            "give the public half: `openssl pkey -in key.pem -pubout -out key.pub.pem`") from None
    except Exception as exc:
        raise IswhmError.at("E530", f"--trust-key: cannot load the key ({type(exc).__name__})", Span(str(path))) from None
    if not isinstance(key, ed25519.Ed25519PublicKey):
        raise IswhmError.at("E530", f"--trust-key: a {type(key).__name__}, not an Ed25519 key", Span(str(path)))
    return key


def key_id(public_key) -> str:
    serialization, _ = _crypto()
    raw = public_key.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)
    return hashlib.sha256(raw).hexdigest()


def sign(private_key, certificate: bytes) -> str:
    """The signature file text over the certificate's bytes."""
    sig = private_key.sign(certificate)
    return f"{FORMAT}\nkey-sha256 {key_id(private_key.public_key())}\n{base64.b64encode(sig).decode('ascii')}\n"


def signature_bytes(text: str) -> bytes:
    """The raw signature of a signature file; ValueError saying what is wrong."""
    lines = text.split("\n")
    if len(lines) < 3 or lines[0] != FORMAT or not lines[1].startswith("key-sha256 "):
        raise ValueError(f"not an {FORMAT} signature file")
    try:
        sig = base64.b64decode(lines[2].strip(), validate=True)
    except (binascii.Error, ValueError):
        raise ValueError("the signature is not base64") from None
    if len(sig) != 64:
        raise ValueError(f"an Ed25519 signature has 64 bytes, this one {len(sig)}")
    return sig


def check(public_key, certificate: bytes, text: str) -> str | None:
    """None when ``text`` is a valid signature by ``public_key`` over ``certificate``, else what is wrong."""
    from cryptography.exceptions import InvalidSignature

    try:
        sig = signature_bytes(text)
    except ValueError as exc:
        return str(exc)
    try:
        public_key.verify(sig, certificate)
    except InvalidSignature:
        claimed = text.split("\n")[1].split(" ", 1)[1].strip()
        if claimed != key_id(public_key):
            return f"signed by key {claimed[:16]}..., not by the trusted key {key_id(public_key)[:16]}..."
        return "the signature does not verify: the certificate changed after signing"
    return None


__all__ = ["FORMAT", "SUFFIX", "check", "key_id", "load_private_key", "load_public_key", "sign", "signature_bytes"]
