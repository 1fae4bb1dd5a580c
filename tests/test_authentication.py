"""Datalink authentication: keys, keystores, verdicts, and attacks through the real graph."""

import json
import os
import random

from fwca_msgs.msg import DatalinkMessage
from nacl.signing import SigningKey
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from test_graph import CLI, engine_summary, fwca

from fwca_core.authentication import (
    key_id_of,
    KEYSTORE_FILE,
    load_keystore,
    load_signing_key,
    make_keys,
    Signer,
    signing_key_file,
    Verifier,
)
from fwca_core.engine import Engine
from fwca_core.errors import ConfigError
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.recording import read_json_topic
from fwca_core.scenario import load_scenario
from fwca_sim.attacker import run_under_attack
from fwca_sim.convert import datalink_signature, ordinal, sign_datalink


def _message(sender='B', sequence=7, stamp_s=3, x=1.0):
    msg = DatalinkMessage()
    msg.header.stamp.sec, msg.header.frame_id = stamp_s, 'map'
    msg.sender, msg.sequence, msg.wing_span = sender, sequence, 10.4
    msg.position.x = x
    msg.maneuvers = ['maintain']
    msg.positions = [x] * 150
    msg.current = [x] * 150
    msg.intent = b'joint'
    return serialize_message(msg)


def test_keys_round_trip_and_the_signing_keys_are_private(tmp_path):
    """make_keys writes a keystore and owner-only key files that load back and match."""
    keystore = make_keys(tmp_path, ['A', 'B'])
    public = load_keystore(keystore, required=['A', 'B'])
    assert set(public) == {'A', 'B'} and public['A'] != public['B']
    for aircraft_id in ('A', 'B'):
        path = signing_key_file(tmp_path, aircraft_id)
        assert os.stat(path).st_mode & 0o077 == 0
        key = load_signing_key(path, aircraft_id, public)
        assert bytes(key.verify_key) == public[aircraft_id]


def test_bad_keystores_and_keys_name_the_file_and_field(tmp_path):
    """Every problem of a keystore or key file is reported with its file and field."""
    keystore = make_keys(tmp_path, ['A', 'B'])
    document = json.loads(keystore.read_text())
    document['keys']['B'] = 'abc'
    document['keys']['C'] = document['keys']['A']
    bad = tmp_path / 'bad.json'
    bad.write_text(json.dumps(document))
    with pytest.raises(ConfigError) as error:
        load_keystore(bad, required=['A', 'B', 'D'])
    text = str(error.value)
    assert f'{bad}: keys.B: must be 64 hex digits' in text
    assert "keys: no key for aircraft 'D'" in text
    assert "keys.C: the same key as 'A'" in text
    public = load_keystore(keystore)
    with pytest.raises(ConfigError, match="aircraft: is 'A', but this agent flies 'B'"):
        load_signing_key(signing_key_file(tmp_path, 'A'), 'B', public)
    with pytest.raises(ConfigError, match='cannot read the signing key'):
        load_signing_key(tmp_path / 'missing.key', 'A', public)


def test_verdicts_forged_tampered_replayed_unsigned():
    """Each kind of bad message gets its own verdict; a good one passes once, then is a replay."""
    keys = {aircraft_id: SigningKey.generate() for aircraft_id in ('A', 'B')}
    verifier = Verifier({k: bytes(v.verify_key) for k, v in keys.items()})
    genuine = sign_datalink(_message(), Signer(keys['B']))
    assert verifier.check('B', 7, *datalink_signature(genuine)) is None
    assert verifier.check('B', 7, *datalink_signature(genuine)) == 'replayed'
    stranger = sign_datalink(_message(sequence=8), Signer(SigningKey.generate()))
    assert verifier.check('B', 8, *datalink_signature(stranger)) == 'forged'
    insider = sign_datalink(_message(sequence=8), Signer(keys['A']))
    assert verifier.check('B', 8, *datalink_signature(insider)) == 'forged'
    assert verifier.check('B', 8, *datalink_signature(_message(sequence=8))) == 'unsigned'
    # the content, the sequence number, the stamp and the sender are all covered
    signed = sign_datalink(_message(sequence=8), Signer(keys['B']))
    for changed in (_message(sequence=8, x=2.0), _message(sequence=9),
                    _message(sequence=8, stamp_s=4), _message(sender='C', sequence=8)):
        key_id, signature, _ = datalink_signature(signed)
        _, _, content = datalink_signature(changed)
        assert verifier.check('B', 8, key_id, signature, content) == 'tampered'
    assert verifier.counts()['dropped_by_reason'] == {
        'forged': 2, 'tampered': 4, 'replayed': 1, 'unsigned': 1}
    assert verifier.counts()['verified'] == 1


def test_verification_does_not_depend_on_arrival_order():
    """Any order of the same messages gives the same verdict per message (graph == engine)."""
    key = SigningKey.generate()
    verifier_keys = {'B': bytes(key.verify_key)}
    messages = [(n, sign_datalink(_message(sequence=n), Signer(key))) for n in range(1, 30)]
    messages += messages[::3]  # replays of every third
    verdicts = []
    for seed in range(3):
        verifier = Verifier(verifier_keys)
        shuffled = list(messages)
        random.Random(seed).shuffle(shuffled)
        for sequence, raw in shuffled:
            verifier.check('B', sequence, *datalink_signature(raw))
        verdicts.append((verifier.verified, dict(verifier.drops)))
    assert verdicts[0] == verdicts[1] == verdicts[2]
    assert verdicts[0][0] == 29 and verdicts[0][1]['replayed'] == 10
    assert key_id_of(verifier_keys['B']) == datalink_signature(messages[0][1])[0]


# ---- through the graph ------------------------------------------------------------------------
def _attacked_run(tmp_path, env, scenario, run_args, attacker_args, name='run'):
    """Return (summary.json, what the attacker sent, the run's folder) of an attacked run."""
    out = tmp_path / name
    summary, sent = run_under_attack(CLI, scenario, out, run_args, attacker_args, env)
    return summary, sent, out


def _decisions(out):
    return sorted(json.dumps(d, sort_keys=True)
                  for d in read_json_topic(out / 'run.mcap', '/avoidance/decisions'))


def test_every_attack_is_dropped_counted_and_changes_nothing(tmp_path, graph_env):
    """Forged, insider-signed, unsigned, replayed and tampered messages for B, in a real graph.

    Authentication on (with a given keystore): every one is dropped and counted by reason, and
    the pairs, activations and decisions are the in-process engine's for the clean link.
    """
    keys = tmp_path / 'keys'
    make_keys(keys, ['A', 'B'])
    summary, sent, out = _attacked_run(
        tmp_path, graph_env, 'head_on', ['--keys', str(keys)],
        ['--victim', 'A', '--target', 'B', '--attacks', 'forge,insider,unsigned,replay,tamper',
         '--insider-key', str(signing_key_file(keys, 'A'))])
    assert all(sent[attack] > 0 for attack in sent), sent
    clean = engine_summary('head_on')
    assert summary['pairs'] == clean['pairs']
    assert summary['activations'] == clean['activations']
    assert summary['datalink'] == clean['datalink']  # nothing of the attack reached the channel
    scenario = load_scenario(scenarios_dir() / 'head_on.yaml', config_dir())
    engine = Engine(scenario, config_dir()).run()
    assert _decisions(out) == sorted(json.dumps(d, sort_keys=True) for d in engine.decisions)
    counts = summary['authentication']
    assert counts['enabled'] and counts['verified'] == clean['datalink']['delivered']
    reasons = counts['dropped_by_reason']
    assert all(reasons[reason] > 0 for reason in reasons), reasons
    # the attacker also sends before the agents start and after they stop: at most all counted
    assert reasons['forged'] <= sent['forge'] + sent['insider']  # A's key in B's name: forged
    assert reasons['unsigned'] <= sent['unsigned'] and reasons['replayed'] <= sent['replay']
    assert reasons['tampered'] <= sent['tamper']
    assert (out / KEYSTORE_FILE).read_text() == (keys / KEYSTORE_FILE).read_text()


def test_without_authentication_a_forger_makes_a_dodge_a_phantom(tmp_path, graph_env):
    """Two aircraft 1 km apart: nobody needs to maneuver, and with authentication nobody does.

    With --no-auth, forged messages that put B 5 m in front of A make A maneuver again and
    again, and B's genuine messages are dropped as out of order behind the forger's sequence
    numbers. This is why authentication is on by default.
    """
    scenario = 'parallel'
    attack = ['--victim', 'A', '--target', 'B', '--attacks', 'forge']
    fooled, sent, _ = _attacked_run(tmp_path, graph_env, scenario, ['--no-auth'], attack,
                                    'fooled')
    assert sent['forge'] > 0
    assert fooled['authentication']['enabled'] is False
    assert {a['id'] for a in fooled['activations']} == {'A'}, fooled['activations']
    assert fooled['datalink']['dropped_by_reason']['out_of_order'] > 0
    guarded, _, _ = _attacked_run(tmp_path, graph_env, scenario, [], attack, 'guarded')
    assert guarded['activations'] == []
    assert guarded['authentication']['dropped_by_reason']['forged'] > 0
    assert guarded['pairs'][0]['min_distance'] > 900.0


def test_an_insider_with_a_valid_key_that_lies_is_caught_by_its_flight(tmp_path, graph_env):
    """B signs correctly but declares its trajectories 100 m north of where it flies.

    Cryptography cannot catch it; the joint strategy's check of flight against declared cone
    can, and does: A names B a liar and flies clear of it.
    """
    out = tmp_path / 'run'
    fwca(['run', 'head_on', '--agent-param', 'debug_liar=B', '--out', str(out)], graph_env)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['authentication']['dropped'] == 0  # every lie was properly signed
    caught = [d for d in read_json_topic(out / 'run.mcap', '/avoidance/decisions')
              if d.get('module') == 'liar' and d.get('kind') == 'caught']
    assert [(d['id'], d['aircraft']) for d in caught] == [('A', 'B')], caught
    assert summary['separation_kept'], summary['pairs']
    assert np.isfinite(summary['pairs'][0]['min_distance'])


def test_a_restarted_sender_s_new_epoch_is_not_a_replay_and_its_old_one_is():
    """Sequence numbers restart at 1 in a new epoch; the dead process's messages are replays."""
    key = SigningKey.generate()
    verifier = Verifier({'B': bytes(key.verify_key)})
    signed = {n: datalink_signature(sign_datalink(_message(sequence=n), Signer(key)))
              for n in (1, 2, 3)}
    for n in (1, 2, 3):
        assert verifier.check('B', ordinal(0, n), *signed[n]) is None
    for n in (1, 2):  # the restarted process, numbering from 1 again
        assert verifier.check('B', ordinal(1, n), *signed[n]) is None
    assert verifier.check('B', ordinal(0, 3), *signed[3]) == 'replayed'  # the old process
    assert verifier.check('B', ordinal(1, 2), *signed[2]) == 'replayed'
    assert verifier.counts()['verified'] == 5
