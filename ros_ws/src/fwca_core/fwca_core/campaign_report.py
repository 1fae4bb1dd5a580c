"""A campaign's report: rates with 95 % bounds, risk ratios, breakdowns, worst cases, figures.

`write_report(out)` reads `DIR/results.parquet` alone and writes `DIR/report.md`,
`DIR/report.json` and the figures (PNG and SVG). docs/campaigns.md describes every figure. An
encounter counts under a condition when both of its arms flew without error; errors are counted
on their own.

Statistics (each method named in the report):
- a rate's 95 % interval is Clopper-Pearson's exact interval (scipy.stats.binomtest);
- the risk ratio is P(LoS | avoidance) / P(LoS | baseline) over the same encounters, its 95 %
  interval Katz's log method (as scipy.stats.contingency.relative_risk computes it; a test holds
  the two equal); when the avoidance arm has no loss Katz's interval is undefined, so 0.5 is added
  to each count for the upper bound alone (Haldane-Anscombe) and the lower bound is 0, and the
  report says so. With no loss in the baseline the ratio is undefined (reported as null).
"""

import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from .campaign_runner import RESULTS

CONFIDENCE = 0.95
WORST_LISTED = 20
RATE_METHOD = 'Clopper-Pearson exact (scipy.stats.binomtest)'
RATIO_METHOD = ('Katz log, as scipy.stats.contingency.relative_risk computes it; with no loss '
                'in the avoidance arm, 0 to the upper bound of 0.5 added to each count '
                '(Haldane-Anscombe)')
FIGURES = ('min_distance_cdf', 'loss_rate_by_n', 'risk_ratio_heatmap')


def clopper_pearson(successes, trials):
    """Return the 95 % Clopper-Pearson interval of a proportion, or (nan, nan) for 0 trials."""
    from scipy.stats import binomtest
    if trials == 0:
        return (math.nan, math.nan)
    interval = binomtest(int(successes), int(trials)).proportion_ci(CONFIDENCE, 'exact')
    return (float(interval.low), float(interval.high))


def katz_interval(cases, total, control_cases, control_total):
    """Return Katz's 95 % log interval of a risk ratio (the method of scipy's relative_risk).

    exp(ln RR +- z sqrt(1/a - 1/n1 + 1/c - 1/n0)); the counts may be fractional (corrected).
    """
    from scipy.stats import norm
    ratio = (cases / total) / (control_cases / control_total)
    spread = norm.ppf(0.5 + CONFIDENCE / 2.0) * math.sqrt(
        1.0 / cases - 1.0 / total + 1.0 / control_cases - 1.0 / control_total)
    return (ratio * math.exp(-spread), ratio * math.exp(spread))


def risk_ratio(cases, total, control_cases, control_total):
    """Return (ratio, (low, high)) of the 95 % risk ratio; NaN where it is undefined."""
    if total == 0 or control_total == 0 or control_cases == 0:
        return math.nan, (math.nan, math.nan)
    ratio = (cases / total) / (control_cases / control_total)
    if cases == 0:
        # Katz's interval needs every cell non-zero: Haldane-Anscombe's 0.5 for its upper
        # bound. Its lower bound would sit above the ratio itself (0): with no loss seen the
        # data cannot rule out 0, as Clopper-Pearson's lower bound of a rate is then 0 too.
        return ratio, (0.0, katz_interval(cases + 0.5, total + 1.0, control_cases + 0.5,
                                          control_total + 1.0)[1])
    return ratio, katz_interval(cases, total, control_cases, control_total)


def _rounded(value, digits=4):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return None
    return round(float(value), digits)


class _Pairs:
    """The two arms of every (unit, condition) side by side, as numpy columns."""

    def __init__(self, rows):
        avoidance = {(r['unit'], r['condition']): r for r in rows if r['arm'] == 'avoidance'}
        baseline = {(r['unit'], r['condition']): r for r in rows if r['arm'] == 'baseline'}
        keys = sorted(set(avoidance) & set(baseline))
        failed = [k for k in keys if avoidance[k]['error'] is not None
                  or baseline[k]['error'] is not None]
        self.errors = len(failed)
        keys = [k for k in keys if k not in set(failed)]
        self.a = [avoidance[k] for k in keys]
        self.b = [baseline[k] for k in keys]

    def column(self, arm, name):
        rows = self.a if arm == 'avoidance' else self.b
        return np.array([r.get(name) for r in rows])

    def subset(self, keep):
        out = _Pairs([])
        out.errors = 0
        out.a = [r for r, k in zip(self.a, keep) if k]
        out.b = [r for r, k in zip(self.b, keep) if k]
        return out

    def __len__(self):
        return len(self.a)


def _count(entry, pairs, measure, column):
    """Put the count, rate and 95 % interval of a boolean column in both arms into entry."""
    n = len(pairs)
    for arm in ('avoidance', 'baseline'):
        count = int(pairs.column(arm, column).astype(bool).sum()) if n else 0
        entry[f'{measure}_{arm}'] = count
        entry[f'{measure}_{arm}_rate'] = _rounded(count / n) if n else None
        entry[f'{measure}_{arm}_ci95'] = [_rounded(v, 5) for v in clopper_pearson(count, n)]


def _los_ratio(entry):
    """Put the risk ratio of entry's lost separation counts, and its interval, into entry."""
    n = entry['encounters']
    ratio, interval = risk_ratio(entry['los_avoidance'], n, entry['los_baseline'], n)
    entry['risk_ratio'] = _rounded(ratio)
    entry['risk_ratio_ci95'] = [_rounded(v) for v in interval]


def summarise(pairs):
    """Return the statistics of a set of paired encounters (one report.json entry)."""
    n = len(pairs)
    entry = {'encounters': n}
    for measure in ('los', 'nmac', 'collision'):
        _count(entry, pairs, measure, measure)
    _los_ratio(entry)
    if n:
        entry['maneuvered_per_encounter'] = _rounded(pairs.column('avoidance',
                                                                  'maneuvered').mean(), 3)
        entry['activations_per_encounter'] = _rounded(pairs.column('avoidance',
                                                                   'activations').mean(), 3)
        entry['switches'] = int(pairs.column('avoidance', 'switches').sum())
        entry['reversals'] = int(pairs.column('avoidance', 'reversals').sum())
        checks = [v for v in pairs.column('avoidance', 'agreement_checks').tolist()
                  if v is not None and not (isinstance(v, float) and math.isnan(v))]
        if checks:
            disagreements = int(np.nansum(np.array(
                pairs.column('avoidance', 'disagreements'), dtype=float)))
            entry['agreement_checks'] = int(sum(checks))
            entry['disagreements'] = disagreements
            entry['disagreement_rate'] = _rounded(disagreements / sum(checks)) \
                if sum(checks) else None
            entry['liars_caught'] = int(np.nansum(np.array(
                pairs.column('avoidance', 'liars_caught'), dtype=float)))
        entry['min_distance_avoidance'] = _rounded(pairs.column('avoidance',
                                                                'min_distance').min(), 2)
        near = pairs.subset(pairs.column('avoidance', 'family') == 'near_miss')
        if len(near):
            nuisance = int((near.column('avoidance', 'activations') > 0).sum())
            entry['near_miss_encounters'] = len(near)
            entry['nuisance_activations'] = nuisance
            entry['nuisance_rate'] = _rounded(nuisance / len(near))
            entry['nuisance_rate_ci95'] = [_rounded(v, 5)
                                           for v in clopper_pearson(nuisance, len(near))]
    resolvable = _resolvable(pairs)
    if resolvable is not None:
        entry['resolvable'] = resolvable
    entry['errors'] = pairs.errors
    return entry


def _resolvable(pairs):
    """Return lost separation between pairs with a cooperative aircraft, or None (all cooperate).

    Only where some aircraft do not cooperate: two of them meeting is beyond any avoidance, and
    counts alike in both arms. Encounters without the columns (older tables) or without a
    cooperative aircraft are left out.
    """
    if not any(r.get('cooperative') is not None and r['cooperative'] < r['n_aircraft']
               for r in pairs.a):
        return None
    known = np.array([a is not None and b is not None for a, b in zip(
        pairs.column('avoidance', 'resolvable_los'), pairs.column('baseline', 'resolvable_los'))])
    judged = pairs.subset(known)
    entry = {'encounters': len(judged)}
    _count(entry, judged, 'los', 'resolvable_los')
    _los_ratio(entry)
    return entry


def _disagreement(entry):
    """Return 'disagreements of checks (rate)', or '-' for a strategy that counts none."""
    if entry.get('disagreement_rate') is None:
        return '-'
    return (f'{entry["disagreements"]} of {entry["agreement_checks"]} '
            f'({100 * entry["disagreement_rate"]:.2f} %)')


# The sky's columns (wind m/s, turbulence level, mismatch fraction) and their calm values: a
# table flown before they existed holds none, which is calm air and nominal airframes.
SKY_COLUMNS = {'wind': 0.0, 'turbulence': 'none', 'mismatch': 0.0}
CONDITION_COLUMNS = ('condition', 'latency', 'jitter', 'loss', 'surveillance_noise', 'wind',
                     'turbulence', 'mismatch', 'strategy')


def with_sky_columns(row):
    """Return a results row with the sky's columns, calm where it has none."""
    return {**row, **{key: calm for key, calm in SKY_COLUMNS.items() if row.get(key) is None}}


def _condition_keys(rows):
    conditions = {}
    for r in rows:
        conditions.setdefault(r['condition'], {key: r[key] for key in CONDITION_COLUMNS})
    return [conditions[c] for c in sorted(conditions)]


def build_report(rows):
    """Return report.json's document from the results rows (calm where they have no sky)."""
    rows = [with_sky_columns(r) for r in rows]
    everything = _Pairs(rows)
    conditions = []
    for keys in _condition_keys(rows):
        pairs = _Pairs([r for r in rows if r['condition'] == keys['condition']])
        conditions.append({**keys, **summarise(pairs)})
    families = sorted({r['family'] for r in everything.a})
    sizes = sorted({int(r['n_aircraft']) for r in everything.a})
    worst = sorted(everything.a, key=lambda r: (r['min_distance'], r['unit'], r['condition']))
    return {
        'methods': {'rate_ci95': RATE_METHOD, 'risk_ratio_ci95': RATIO_METHOD},
        'conditions': conditions,
        'overall': summarise(everything),
        'by_family': {f: summarise(everything.subset(everything.column('avoidance', 'family')
                                                     == f)) for f in families},
        'by_n': {str(n): summarise(everything.subset(everything.column('avoidance',
                                                                       'n_aircraft') == n))
                 for n in sizes},
        'worst': [{key: (_rounded(r[key], 3) if isinstance(r[key], float) else r[key])
                   for key in ('encounter', 'family', 'n_aircraft', 'condition', 'strategy',
                               'latency', 'jitter', 'loss', 'surveillance_noise', 'wind',
                               'turbulence', 'mismatch', 'min_distance', 'closest_pair',
                               't_closest', 'safe_distance')}
                  for r in worst[:WORST_LISTED]],
    }


def _fmt_rate(entry, measure, arm):
    count = entry[f'{measure}_{arm}']
    low, high = entry[f'{measure}_{arm}_ci95']
    if not entry['encounters']:
        return '-'
    return f'{count} ({100 * count / entry["encounters"]:.2f} %, {100 * low:.2f}-' \
           f'{100 * high:.2f})'


def _fmt_ratio(entry):
    ratio, (low, high) = entry['risk_ratio'], entry['risk_ratio_ci95']
    if ratio is None:
        return 'undefined (no baseline loss)'
    return f'{ratio:.4f} ({low:.4f}-{high:.4f})'


def _table(title, entries, label):
    lines = [f'### {title}', '',
             f'| {label} | encounters | LoS avoidance | LoS baseline | risk ratio (95 %) | '
             f'NMAC avoidance | NMAC baseline | collision avoidance | collision baseline | '
             f'maneuvered / encounter | errors |',
             '| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |']
    for name, e in entries:
        lines.append(
            f'| {name} | {e["encounters"]} | {_fmt_rate(e, "los", "avoidance")} | '
            f'{_fmt_rate(e, "los", "baseline")} | {_fmt_ratio(e)} | '
            f'{_fmt_rate(e, "nmac", "avoidance")} | {_fmt_rate(e, "nmac", "baseline")} | '
            f'{_fmt_rate(e, "collision", "avoidance")} | '
            f'{_fmt_rate(e, "collision", "baseline")} | '
            f'{e.get("maneuvered_per_encounter", "-")} | {e["errors"]} |')
    return lines + ['']


def condition_label(c):
    """Return a condition's short name: latency / jitter / loss / noise / strategy.

    The sky (wind, turbulence, mismatch) is named when it is not calm.
    """
    sky = ''
    if c.get('wind', 0.0) or c.get('turbulence', 'none') != 'none' or c.get('mismatch', 0.0):
        sky = (f' / wind {c["wind"]:g} m/s, {c["turbulence"]} turbulence, mismatch '
               f'{100 * c["mismatch"]:g} %')
    return (f'{c["condition"]}: {c["latency"]:g} s / {c["jitter"]:g} s / '
            f'{100 * c["loss"]:g} % / {c["surveillance_noise"]:g} m{sky} / {c["strategy"]}')


def report_markdown(report, out, title):
    """Return report.md's text."""
    o = report['overall']
    lines = [f'# Campaign {title}', '',
             f'{o["encounters"]} paired encounter flights (an encounter under one condition, '
             f'with avoidance and as the baseline); {o["errors"]} with an error are left out. '
             f'Lost separation (LoS): minimum distance below the safe distance; NMAC proxy: '
             f'below MASD (DSD + the two wing spans); collision proxy: below one wing span. '
             f'Counts with rate and 95 % interval ({RATE_METHOD}); risk ratio with 95 % '
             f'interval ({RATIO_METHOD}).', '']
    lines += _table('Overall', [('all', o)], 'set')
    lines += _table('By condition (latency / jitter / loss / surveillance noise / strategy)',
                    [(condition_label(c), c) for c in report['conditions']], 'condition')
    if 'resolvable' in o:
        lines += ['### Pairs that avoidance can act on', '',
                  'Some aircraft do not cooperate, and two of them meeting is beyond any '
                  'avoidance (it counts alike in both arms). Lost separation between pairs with '
                  'at least one cooperative aircraft:', '',
                  '| condition | encounters | LoS avoidance | LoS baseline | risk ratio (95 %) |',
                  '| --- | ---: | ---: | ---: | ---: |']
        for c in report['conditions'] + [{'condition': 'all', **o}]:
            r = c.get('resolvable')
            if r is None:
                continue
            name = condition_label(c) if 'latency' in c else 'all'
            lines.append(f'| {name} | {r["encounters"]} | {_fmt_rate(r, "los", "avoidance")} '
                         f'| {_fmt_rate(r, "los", "baseline")} | {_fmt_ratio(r)} |')
        lines.append('')
    lines += _table('By family', list(report['by_family'].items()), 'family')
    lines += _table('By number of aircraft', list(report['by_n'].items()), 'N')
    lines += ['### Nuisance, maneuvers, switches', '',
              '| condition | near-miss encounters | with an activation (nuisance) | '
              'maneuvered / encounter | activations / encounter | switches | reversals | '
              'disagreement at activation | liars caught |',
              '| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |']
    for c in report['conditions'] + [{'condition': 'all', **o}]:
        name = condition_label(c) if 'latency' in c else 'all'
        nuisance = '-' if 'nuisance_rate' not in c else \
            f'{c["nuisance_activations"]} ({100 * c["nuisance_rate"]:.1f} %, ' \
            f'{100 * c["nuisance_rate_ci95"][0]:.1f}-{100 * c["nuisance_rate_ci95"][1]:.1f})'
        lines.append(f'| {name} | {c.get("near_miss_encounters", 0)} | {nuisance} | '
                     f'{c.get("maneuvered_per_encounter", "-")} | '
                     f'{c.get("activations_per_encounter", "-")} | {c.get("switches", 0)} | '
                     f'{c.get("reversals", 0)} | {_disagreement(c)} | '
                     f'{c.get("liars_caught", "-")} |')
    lines += ['', f'### The {WORST_LISTED} worst encounters (avoidance arm)', '',
              '| encounter | family | N | condition | min distance m | pair | t s | replay |',
              '| --- | --- | ---: | ---: | ---: | --- | ---: | --- |']
    for w in report['worst']:
        lines.append(f'| {w["encounter"]} | {w["family"]} | {w["n_aircraft"]} | '
                     f'{w["condition"]} | {w["min_distance"]:.1f} | {w["closest_pair"]} | '
                     f'{w["t_closest"]:.2f} | `{replay_command(out, w)}` |')
    lines += ['', '### Figures', '']
    lines += [f'![{name}]({name}.png)' for name in FIGURES]
    return '\n'.join(lines) + '\n'


def replay_command(out, worst):
    """Return the one command line that flies a listed encounter again in `sim`.

    A campaign folder inside the project is named from the project's root, where the command
    runs, so that a report names no machine's path.
    """
    from .paths import project_root
    name = f'{worst["encounter"]}-c{worst["condition"]}'
    folder = Path(out).resolve()
    if folder.is_relative_to(project_root().resolve()):
        folder = folder.relative_to(project_root().resolve())
    # An exported scenario carries no strategy (the scenario format has none): the row's goes
    # on the command line.
    strategy = f' --strategy {worst["strategy"]}' if worst.get('strategy') else ''
    return (f'tools/fwca campaign export {folder} {worst["encounter"]} --condition '
            f'{worst["condition"]} --out {name}.yaml && tools/fwca sim {name}.yaml{strategy}')


def write_report(out, title=None):
    """Write report.md, report.json and the figures of a campaign folder; return the report."""
    out = Path(out)
    rows = [with_sky_columns(r) for r in pq.read_table(out / RESULTS).to_pylist()]
    report = build_report(rows)
    (out / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    write_figures(rows, report, out)
    if title is None:
        info = out / 'campaign.json'
        title = json.loads(info.read_text())['name'] if info.is_file() else out.name
    (out / 'report.md').write_text(report_markdown(report, out, title))
    return report


def write_figures(rows, report, out):
    """Write the CDF of minimum separation, LoS rate by N and the risk-ratio heat map."""
    from .figures import new_figure
    pairs = _Pairs(rows)
    safe = pairs.column('avoidance', 'safe_distance') if len(pairs) else np.array([60.0])

    fig = new_figure()
    ax = fig.add_subplot()
    for arm, colour in (('avoidance', '#1f77b4'), ('baseline', '#7f7f7f')):
        values = np.sort(pairs.column(arm, 'min_distance')) if len(pairs) else np.array([])
        if len(values):
            ax.step(values, np.arange(1, len(values) + 1) / len(values), where='post',
                    color=colour, label=f'{arm} ({len(values)})')
    for value in np.unique(safe):
        ax.axvline(value, color='#d62728', linestyle='--', linewidth=1.0,
                   label=f'safe distance {value:g} m')
    ax.set_xscale('symlog', linthresh=10.0)
    ax.set(xlabel='minimum separation of the encounter, m', ylabel='share of encounters',
           title='Distribution (CDF) of minimum separation, every condition')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='lower right')
    _save(fig, out, 'min_distance_cdf')

    fig = new_figure()
    ax = fig.add_subplot()
    sizes = sorted(report['by_n'], key=int)
    for arm, colour in (('avoidance', '#1f77b4'), ('baseline', '#7f7f7f')):
        rates = [report['by_n'][n][f'los_{arm}_rate'] or 0.0 for n in sizes]
        low = [report['by_n'][n][f'los_{arm}_ci95'][0] or 0.0 for n in sizes]
        high = [report['by_n'][n][f'los_{arm}_ci95'][1] or 0.0 for n in sizes]
        x = np.array([int(n) for n in sizes], dtype=float)
        ax.errorbar(x, rates, yerr=[np.subtract(rates, low), np.subtract(high, rates)],
                    marker='o', capsize=3, color=colour, label=arm)
    ax.set(xlabel='aircraft in the encounter', ylabel='rate of lost separation',
           title='Lost separation by number of aircraft (95 % Clopper-Pearson)', ylim=(0, 1.05))
    ax.grid(True, alpha=0.3)
    ax.legend()
    _save(fig, out, 'loss_rate_by_n')

    fig = new_figure()
    strategies = sorted({c['strategy'] for c in report['conditions']})
    for s_index, strategy in enumerate(strategies):
        ax = fig.add_subplot(1, len(strategies), s_index + 1)
        cells = [c for c in report['conditions'] if c['strategy'] == strategy]
        latencies = sorted({c['latency'] for c in cells})
        losses = sorted({c['loss'] for c in cells})
        grid = np.full((len(latencies), len(losses)), np.nan)
        for i, latency in enumerate(latencies):
            for j, loss in enumerate(losses):
                chosen = _Pairs([r for r in rows if r['strategy'] == strategy
                                 and r['latency'] == latency and r['loss'] == loss])
                entry = summarise(chosen)
                grid[i, j] = np.nan if entry['risk_ratio'] is None else entry['risk_ratio']
                ax.text(j, i, '-' if entry['risk_ratio'] is None else
                        f'{entry["risk_ratio"]:.3f}\n({entry["encounters"]})',
                        ha='center', va='center', fontsize=9)
        image = ax.imshow(grid, cmap='RdYlGn_r', vmin=0.0, vmax=max(0.05, np.nanmax(grid))
                          if np.isfinite(grid).any() else 1.0, origin='lower', aspect='auto')
        ax.set_xticks(range(len(losses)), [f'{100 * v:g} %' for v in losses])
        ax.set_yticks(range(len(latencies)), [f'{v:g} s' for v in latencies])
        ax.set(xlabel='datalink loss', ylabel='datalink latency', title=f'{strategy}')
        fig.colorbar(image, ax=ax, label='risk ratio')
    fig.suptitle('Risk ratio over latency x loss (other axes pooled; encounters in brackets)')
    _save(fig, out, 'risk_ratio_heatmap')


def _save(fig, out, name):
    """Write PNG and SVG; the same report gives the same bytes (no date, fixed SVG ids)."""
    import matplotlib
    with matplotlib.rc_context({'svg.hashsalt': 'fwca'}):
        for suffix in ('png', 'svg'):
            fig.savefig(Path(out) / f'{name}.{suffix}', dpi=110,
                        metadata={'Date': None} if suffix == 'svg' else None)
