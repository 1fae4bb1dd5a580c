"""A datalink attacker with a valid ROS connection, for tests and docs/RELIABILITY.md.

    python -m fwca_sim.attacker --victim A --target B [--attacks forge,unsigned,replay,tamper]
        [--insider-key KEYS/C.key] [--period 0.05]

It joins the graph's DDS domain like any process and publishes on /datalink, in the target's
name, messages built to make the victim act:

- forge: the target "declares" every option on top of the victim's own plan (5 m aside), signed
  with a key of the attacker's own (forged: unknown key);
- insider: the same forgery signed with another aircraft's valid key (--insider-key; forged:
  the wrong key for the sender);
- unsigned: the same forgery with no signature;
- replay: a genuine message of the target's from a second or more ago, byte for byte;
- tamper: the target's latest genuine message with one trajectory coordinate moved by 50 m.

Forgeries carry sequence numbers from 10**6 up, so that an agent without authentication takes
them as the target's newest messages. On SIGTERM it prints what it sent as one JSON line.
"""

import argparse
from collections import deque
import json
from pathlib import Path
import signal
import sys

from fwca_msgs.msg import DatalinkMessage
from nacl.signing import SigningKey
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

from fwca_core.authentication import load_keystore, load_signing_key, Signer

from . import topics
from .convert import MalformedMessageError, peek_datalink, sign_datalink

ATTACKS = ('forge', 'insider', 'unsigned', 'replay', 'tamper')
FORGED_SEQUENCE_BASE = 10 ** 6
FORGED_OFFSET_M = 5.0  # the forged target flies this far east of the victim's plan
TAMPER_SHIFT_M = 50.0
REPLAY_AGE_MESSAGES = 10  # replay a genuine message this many messages old (1 s at 10 Hz)


class Attacker:
    """What the attacker keeps of the genuine traffic, and the messages it makes of it."""

    def __init__(self, victim, target, insider=None):
        self.victim, self.target = victim, target
        self.own = Signer(SigningKey.generate())
        self.insider = insider
        self.victim_latest = None  # raw bytes of the victim's latest genuine message
        self.target_history = deque(maxlen=REPLAY_AGE_MESSAGES + 1)
        self.sequence = FORGED_SEQUENCE_BASE
        self.sent = dict.fromkeys(ATTACKS, 0)
        self.published = set()  # hashes of what the attacker sent (DDS hands it back)

    def hear(self, raw):
        """Keep the victim's and the target's genuine messages (not the attacker's own)."""
        if hash(bytes(raw)) in self.published:
            return
        try:
            _, sender, sequence, _ = peek_datalink(raw)
        except MalformedMessageError:
            return
        if sequence >= FORGED_SEQUENCE_BASE:
            return
        if sender == self.victim:
            self.victim_latest = bytes(raw)
        elif sender == self.target:
            self.target_history.append(bytes(raw))

    def forgery(self):
        """Return an unsigned message of the target's sitting on the victim's plan, or None."""
        if self.victim_latest is None:
            return None
        msg = deserialize_message(self.victim_latest, DatalinkMessage)
        offset = np.array([FORGED_OFFSET_M, 0.0, 0.0])
        current = np.asarray(msg.current, dtype=float).reshape(-1, 3) + offset
        msg.sender = self.target
        self.sequence += 1
        msg.sequence = self.sequence
        msg.position.x += FORGED_OFFSET_M
        msg.positions = np.tile(current, (len(msg.maneuvers), 1)).ravel().tolist()
        msg.current = current.ravel().tolist()
        msg.recovery = []
        msg.active = ''
        msg.key_id = np.zeros(8, dtype=np.uint8)  # unsigned until sign_datalink signs it
        msg.signature = np.zeros(64, dtype=np.uint8)
        return serialize_message(msg)

    def messages(self, attacks):
        """Return [(attack, raw bytes)] to publish now."""
        out = []
        forged = self.forgery() if {'forge', 'insider', 'unsigned'} & set(attacks) else None
        if forged is not None:
            if 'forge' in attacks:
                out.append(('forge', sign_datalink(forged, self.own)))
            if 'insider' in attacks and self.insider is not None:
                out.append(('insider', sign_datalink(forged, self.insider)))
            if 'unsigned' in attacks:
                out.append(('unsigned', forged))
        if 'replay' in attacks and len(self.target_history) > REPLAY_AGE_MESSAGES:
            out.append(('replay', self.target_history[0]))
        if 'tamper' in attacks and self.target_history:
            out.append(('tamper', tampered(self.target_history[-1])))
        for attack, raw in out:
            self.sent[attack] += 1
            self.published.add(hash(raw))
        return out


def tampered(raw):
    """Return a genuine message with its declared position and first point moved 50 m east.

    Decoded and encoded again, as a relay that edits what it forwards would: the key id and
    signature travel along unchanged.
    """
    msg = deserialize_message(raw, DatalinkMessage)
    msg.position.x += TAMPER_SHIFT_M
    msg.positions[0] += TAMPER_SHIFT_M
    return serialize_message(msg)


def run_under_attack(fwca, scenario, out, run_args, attacker_args, env, timeout=600):
    """Fly `scenario` with `fwca run` while an attacker process publishes on /datalink.

    :param fwca: the command that is tools/fwca (a list); env: the graph's environment
    :returns: (summary.json of the run, {attack: messages the attacker sent})

    The per-tick delay stretches the lockstep run (the outcome does not depend on it) so that
    the attacker has seconds of flight to act in.
    """
    import subprocess
    attacker = subprocess.Popen([sys.executable, '-m', 'fwca_sim.attacker', *attacker_args],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
    try:
        run = subprocess.run([*fwca, 'run', str(scenario), '--agent-param',
                              'debug_tick_delay=0.02', '--out', str(out), *run_args], env=env,
                             capture_output=True, text=True, timeout=timeout)
    finally:
        attacker.terminate()
        output, _ = attacker.communicate(timeout=20)
    if run.returncode != 0:
        raise RuntimeError(f'fwca run {scenario} exited {run.returncode}:\n{run.stderr}')
    lines = output.strip().splitlines()
    if not lines or not lines[-1].startswith('{'):
        raise RuntimeError(f'the attacker said:\n{output}')
    summary = json.loads((Path(out) / 'summary.json').read_text())
    return summary, json.loads(lines[-1])['sent']


def main(argv=None):
    """Run the attacker until SIGTERM; print {attack: messages sent} as JSON."""
    import rclpy
    parser = argparse.ArgumentParser(prog='python -m fwca_sim.attacker', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--victim', required=True, help='aircraft id the forgeries aim at')
    parser.add_argument('--target', required=True, help='aircraft id the attacker poses as')
    parser.add_argument('--attacks', default=','.join(a for a in ATTACKS if a != 'insider'),
                        help=f'comma-separated, of {", ".join(ATTACKS)}')
    parser.add_argument('--insider-key', default=None, metavar='FILE',
                        help="another aircraft's signing key file (its keystore.json beside it)")
    parser.add_argument('--period', type=float, default=0.05, metavar='S',
                        help='wall seconds between bursts')
    options = parser.parse_args(argv)
    attacks = options.attacks.split(',')
    unknown = [a for a in attacks if a not in ATTACKS]
    if unknown:
        parser.error(f'--attacks: unknown {", ".join(unknown)}; known: {", ".join(ATTACKS)}')
    insider = None
    if options.insider_key:
        path = Path(options.insider_key)
        owner = json.loads(path.read_text())['aircraft']
        insider = Signer(load_signing_key(path, owner, load_keystore(path.parent /
                                                                      'keystore.json')))
    attacker = Attacker(options.victim, options.target, insider)
    rclpy.init()
    node = rclpy.create_node('attacker')
    publisher = node.create_publisher(DatalinkMessage, '/' + topics.DATALINK.name,
                                      topics.DATALINK.qos)
    node.create_subscription(DatalinkMessage, '/' + topics.DATALINK.name, attacker.hear,
                             topics.DATALINK.qos, raw=True)

    def burst():
        for _, raw in attacker.messages(attacks):
            publisher.publish(raw)

    node.create_timer(options.period, burst)
    stopping = []
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(True))
    while rclpy.ok() and not stopping:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({'sent': attacker.sent}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
