"""cpu_ledger: charges are exclusive (a callee's CPU is its own category's, not its caller's),
what is booked adds up to what the thread spent, and dump() writes the books since mark()."""
from __future__ import annotations

import json
import time

from swarm_common import cpu_ledger


def burn(seconds: float) -> None:
    end = time.thread_time() + seconds
    while time.thread_time() < end:
        pass


def test_nested_charges_are_exclusive_and_add_up_to_the_threads_cpu(monkeypatch):
    monkeypatch.setattr(cpu_ledger, 'totals', {})
    monkeypatch.setattr(cpu_ledger, 'counts', {})
    inner = cpu_ledger.charged('auth', lambda: burn(0.03))

    def outer_fn() -> None:
        burn(0.02)
        inner()
        inner()
    outer = cpu_ledger.charged('send', outer_fn)
    t0 = time.thread_time()
    outer()
    spent = time.thread_time() - t0
    t = cpu_ledger.totals
    assert cpu_ledger.counts == {'auth': 2, 'send': 1}
    assert 0.06 <= t['auth'] < 0.06 + 0.02  # its own two burns, not the caller's
    assert 0.02 <= t['send'] < 0.02 + 0.02  # the caller's burn alone
    assert abs(t['auth'] + t['send'] - spent) < 0.005


def test_dump_writes_the_books_since_mark_with_the_main_threads_rest(monkeypatch, tmp_path):
    monkeypatch.setattr(cpu_ledger, 'totals', {})
    monkeypatch.setattr(cpu_ledger, 'counts', {})
    monkeypatch.setattr(cpu_ledger, 'FOLDER', str(tmp_path))
    monkeypatch.setattr(cpu_ledger, 'ENABLED', True)
    monkeypatch.setattr(cpu_ledger, '_mark', None)
    work = cpu_ledger.charged('control', lambda: burn(0.02))
    work()  # before the mark: start-up, not counted
    cpu_ledger.mark()
    cpu_ledger.mark()  # the first mark holds
    work()
    burn(0.01)
    path = cpu_ledger.dump('probe')
    data = json.loads(path.read_text())
    assert path.name.startswith('probe-') and data['marked']
    assert data['calls'] == {'control': 1}
    assert 0.02 <= data['categories']['control'] < 0.035
    assert data['other_s'] >= 0.01
    assert data['main_thread_cpu_s'] >= data['categories']['control'] + 0.01


def test_off_the_ledger_wraps_nothing(monkeypatch):
    monkeypatch.setattr(cpu_ledger, 'ENABLED', False)

    class Probe:
        def f(self) -> int:
            return 1
    before = Probe.f
    cpu_ledger.charge_method(Probe, 'f', 'control')
    assert Probe.f is before and cpu_ledger.dump('x') is None
