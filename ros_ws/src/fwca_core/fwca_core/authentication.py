"""Datalink authentication: every aircraft's Ed25519 key, the swarm's keystore, the checks.

Any process in the DDS domain can publish on the datalink (SROS2 is compiled out of the
wheels), so an agent signs what it sends and believes only what its sender's key signed. The
signature covers the whole serialized message but the signature itself: content, sender,
sequence number and stamp. Files (docs/formats.md, "Datalink authentication"):

- the keystore, ``keystore.json``: ``{"format": "fwca-keystore/1", "algorithm": "ed25519",
  "keys": {aircraft id: public key, 64 hex digits}}``, the swarm's public keys;
- one signing key per aircraft, ``<id>.key``: ``{"format": "fwca-signing-key/1", "aircraft":
  id, "seed": 64 hex digits}``, read only by that aircraft's agent.

A message names its signer by key id: the first 8 bytes of SHA-256 of its public key. The
verdict is one of VERDICTS: a key id nobody in the keystore has, or another aircraft's, is
'forged'; the sender's own key id with a signature that does not verify is 'tampered' (a
forger who copies the sender's key id cannot be told from a tamperer, and counts here); all-zero
fields are 'unsigned'; a verified sequence number already verified from that sender is
'replayed'. No ROS import: the nodes find the signed bytes (fwca_sim.convert).
"""

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
import hashlib
import json
import os
from pathlib import Path

from nacl.exceptions import BadSignatureError
from nacl.signing import SigningKey, VerifyKey

from .errors import ConfigError

KEYSTORE_FORMAT = 'fwca-keystore/1'
SIGNING_KEY_FORMAT = 'fwca-signing-key/1'
KEYSTORE_FILE = 'keystore.json'
KEY_ID_BYTES = 8
SIGNATURE_BYTES = 64
UNSIGNED_KEY_ID = bytes(KEY_ID_BYTES)
VERDICTS = ('forged', 'tampered', 'replayed', 'unsigned')  # the drop reasons, in summary order
EPOCH_SHIFT = 32  # a message's order: epoch << EPOCH_SHIFT, plus its sequence number


def key_id_of(public_key: bytes) -> bytes:
    """Return the key id of a 32-byte Ed25519 public key (first 8 bytes of its SHA-256)."""
    return hashlib.sha256(public_key).digest()[:KEY_ID_BYTES]


def signing_key_file(folder: str | Path, aircraft_id: str) -> Path:
    """Return where an aircraft's signing key lives in a keys folder."""
    return Path(folder) / f'{aircraft_id}.key'


def make_keys(folder: str | Path, aircraft_ids: Iterable[str]) -> Path:
    """Make a fresh key per aircraft in `folder`; write the keystore; return its path.

    The signing keys are written readable by the owner only. Keys are random (never drawn from
    the run's seed: whoever knows a seed could otherwise sign for the swarm).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    public = {}
    for aircraft_id in aircraft_ids:
        key = SigningKey.generate()
        path = signing_key_file(folder, aircraft_id)
        descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(descriptor, 'w') as stream:
            json.dump({'format': SIGNING_KEY_FORMAT, 'aircraft': aircraft_id,
                       'seed': bytes(key).hex()}, stream)
        public[aircraft_id] = bytes(key.verify_key).hex()
    keystore = folder / KEYSTORE_FILE
    keystore.write_text(json.dumps({'format': KEYSTORE_FORMAT, 'algorithm': 'ed25519',
                                    'keys': public}, indent=2) + '\n')
    return keystore


def _read_json(path: Path, what: str) -> dict:
    try:
        document = json.loads(path.read_text())
    except OSError as error:
        raise ConfigError([f'{path}: cannot read the {what}: {error.strerror}']) from None
    except ValueError as error:
        raise ConfigError([f'{path}: the {what} is not JSON: {error}']) from None
    if not isinstance(document, dict):
        raise ConfigError([f'{path}: the {what} must be a JSON object'])
    return document


def _hex_key(path: Path, field: str, text: object) -> bytes:
    try:
        raw = bytes.fromhex(text) if isinstance(text, str) else b''
    except ValueError:
        raw = b''
    if len(raw) != 32:
        raise ConfigError([f'{path}: {field}: must be 64 hex digits (a 32-byte Ed25519 key)'])
    return raw


def load_keystore(path: str | Path, required: Iterable[str] = ()) -> dict[str, bytes]:
    """Return {aircraft id: 32-byte public key} of a keystore file, checked.

    :param required: ids that must have a key (the cooperative aircraft of the run)
    """
    path = Path(path)
    document = _read_json(path, 'keystore')
    problems = []
    if document.get('format') != KEYSTORE_FORMAT:
        problems.append(f"{path}: format: must be '{KEYSTORE_FORMAT}', "
                        f"got {document.get('format')!r}")
    if document.get('algorithm') != 'ed25519':
        problems.append(f"{path}: algorithm: must be 'ed25519', "
                        f"got {document.get('algorithm')!r}")
    keys = document.get('keys')
    if not isinstance(keys, dict):
        raise ConfigError(problems + [f'{path}: keys: must be a mapping of aircraft id to key'])
    public = {}
    for aircraft_id, text in keys.items():
        try:
            public[str(aircraft_id)] = _hex_key(path, f'keys.{aircraft_id}', text)
        except ConfigError as error:
            problems.extend(error.problems)
    problems += [f'{path}: keys: no key for aircraft {aircraft_id!r}'
                 for aircraft_id in required if aircraft_id not in keys]
    owners: dict[bytes, str] = {}
    for aircraft_id, key in public.items():
        if key in owners:
            problems.append(f'{path}: keys.{aircraft_id}: the same key as {owners[key]!r}')
        owners[key] = aircraft_id
    if problems:
        raise ConfigError(problems)
    return public


def load_signing_key(path: str | Path, aircraft_id: str,
                     keystore: Mapping[str, bytes]) -> SigningKey:
    """Return an aircraft's signing key from its file, checked against the keystore."""
    path = Path(path)
    document = _read_json(path, 'signing key')
    if document.get('format') != SIGNING_KEY_FORMAT:
        raise ConfigError([f"{path}: format: must be '{SIGNING_KEY_FORMAT}', "
                           f"got {document.get('format')!r}"])
    if document.get('aircraft') != aircraft_id:
        raise ConfigError([f'{path}: aircraft: is {document.get("aircraft")!r}, but this agent '
                           f'flies {aircraft_id!r}'])
    key = SigningKey(_hex_key(path, 'seed', document.get('seed')))
    if keystore.get(aircraft_id) != bytes(key.verify_key):
        raise ConfigError([f"{path}: seed: its public key is not the keystore's for "
                           f'{aircraft_id!r}'])
    return key


@dataclass
class Signer:
    """One aircraft's signing: its key and key id."""

    key: SigningKey

    @property
    def key_id(self) -> bytes:
        """Return this signer's 8-byte key id."""
        return key_id_of(bytes(self.key.verify_key))

    def sign(self, signed_bytes: bytes) -> bytes:
        """Return the 64-byte Ed25519 signature of `signed_bytes`."""
        return self.key.sign(signed_bytes).signature


class Verifier:
    """One receiver's checks: whose key signed a message, whether it verifies, replays.

    :param keystore: {aircraft id: public key}
    """

    def __init__(self, keystore: Mapping[str, bytes]) -> None:
        self.keys = {aircraft_id: VerifyKey(key) for aircraft_id, key in keystore.items()}
        self.owner_of = {key_id_of(key): aircraft_id for aircraft_id, key in keystore.items()}
        self.verified = 0
        self.drops = dict.fromkeys(VERDICTS, 0)
        self._seen: dict[str, set[int]] = {}  # sender -> sequences verified above the floor
        self._floor: dict[str, int] = {}  # sender -> every sequence up to this was verified

    def check(self, sender: str, sequence: int, key_id: bytes, signature: bytes,
              signed_bytes: bytes) -> str | None:
        """Return None if the message is the sender's and new, else its VERDICTS reason.

        `sequence` orders the sender's messages: its epoch times 2**32 plus its sequence
        number, so a message of an older epoch (a process since restarted) is a replay too.

        A drop is counted; a message that passes is counted as verified and its sequence
        number remembered (so a copy of it later is 'replayed').
        """
        verdict = self._verdict(sender, sequence, key_id, signature, signed_bytes)
        if verdict is not None:
            self.drops[verdict] += 1
            return verdict
        self.verified += 1
        floor = self._floor.get(sender, 0)
        if sequence >> EPOCH_SHIFT > floor >> EPOCH_SHIFT:  # a restarted sender: a new epoch
            floor = sequence >> EPOCH_SHIFT << EPOCH_SHIFT
            self._seen[sender] = set()
        seen = self._seen.setdefault(sender, set())
        seen.add(sequence)
        while floor + 1 in seen:  # keep the memory small: a floor and the few above it
            floor += 1
            seen.discard(floor)
        self._floor[sender] = floor
        return None

    def _verdict(self, sender: str, sequence: int, key_id: bytes, signature: bytes,
                 signed_bytes: bytes) -> str | None:
        if key_id == UNSIGNED_KEY_ID and not any(signature):
            return 'unsigned'
        owner = self.owner_of.get(bytes(key_id))
        if owner != sender or sender not in self.keys:
            return 'forged'
        try:
            self.keys[sender].verify(signed_bytes, bytes(signature))
        except BadSignatureError:
            return 'tampered'
        if sequence <= self._floor.get(sender, 0) or sequence in self._seen.get(sender, ()):
            return 'replayed'
        return None

    def counts(self) -> dict:
        """Return the counts as summary.json's `authentication` block has them."""
        return {'enabled': True, 'verified': self.verified,
                'dropped': sum(self.drops.values()), 'dropped_by_reason': dict(self.drops)}


def disabled_counts() -> dict:
    """Return the `authentication` block of a receiver that checks nothing."""
    return {'enabled': False, 'verified': 0, 'dropped': 0,
            'dropped_by_reason': dict.fromkeys(VERDICTS, 0)}


def total_authentication(blocks: Iterable[Mapping]) -> dict | None:
    """Add receivers' authentication blocks up; None when there are none (in-process runs)."""
    blocks = list(blocks)
    if not blocks:
        return None
    reasons = dict.fromkeys(VERDICTS, 0)
    for block in blocks:
        for reason, count in block.get('dropped_by_reason', {}).items():
            reasons[reason] = reasons.get(reason, 0) + int(count)
    return {'enabled': all(b.get('enabled', False) for b in blocks),
            'verified': sum(int(b.get('verified', 0)) for b in blocks),
            'dropped': sum(int(b.get('dropped', 0)) for b in blocks),
            'dropped_by_reason': reasons}
