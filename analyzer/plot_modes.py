#!/usr/bin/python3
"""Plots a hapnet recording and its modal analysis in the style of Shimono, Hatta and Motoi (2013).

Usage: plot_modes.py --recording REC.csv --modes MODES.csv --outdir DIR [--title TEXT]
                     [--max-points 20000]

Writes DIR/fig6_bilateral.png (Fig. 6: actuator positions and forces on master and slave, position
and force modal information) and DIR/fig7_indices.png (Fig. 7: THD of position and force, content
rates of position and force) and prints the paths written.

Phase spans (contiguous runs of the optional `phase` column) are shaded. Each file is decimated to
at most --max-points rows by taking every k-th data row before parsing, so phase boundaries are
resolved to k samples. NaN values appear as gaps.
"""
import argparse
import csv
import itertools
import math
import os
import sys

import numpy as np
import matplotlib

matplotlib.use('Agg')
matplotlib.rcParams['axes.formatter.useoffset'] = False   # no offset text colliding with legends
matplotlib.rcParams['axes.formatter.limits'] = (-4, 5)
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

PROG = 'plot_modes.py'
FIGSIZE = (12, 9)
DPI = 150

PHASE_COLOURS = {
    'free': '#d9d9d9',
    'grasp': '#b8e3b0',
    'horizontal': '#b3cde8',
    'vertical': '#f9cf9c',
    'release': '#dcc6e8',
}
EXTRA_PHASE_COLOURS = ['#f7f3a1', '#f4b6c2', '#b2e2e2', '#e6d3b3', '#c7e9c0', '#fdd0a2']

MODE_MEANING = {'a0': 'grasp', 'a1': 'horizontal', 'b1': 'vertical'}


class InputError(Exception):
    pass


def mode_names(n_modes):
    names = ['a0']
    order = 1
    while len(names) < n_modes:
        names.append(f'a{order}')
        if len(names) < n_modes:
            names.append(f'b{order}')
        order += 1
    return names[:n_modes]


def mode_label(symbol, mode):
    meaning = MODE_MEANING.get(mode)
    if meaning is None:
        order = int(mode[1:])
        suffix = {2: 'nd', 3: 'rd'}.get(order, 'th')
        meaning = f'{order}{suffix} {"horiz." if mode[0] == "a" else "vert."}'
    return f'${symbol}_{{{mode}}}$ {meaning}'


# ----------------------------------------------------------------------------------------------
# reading


class Table:
    """Decimated numeric columns of one CSV file plus an optional string `phase` column."""

    def __init__(self, path, meta, header, cols, phase, step, rows_total):
        self.path = path
        self.meta = meta
        self.header = header
        self.cols = cols
        self.phase = phase
        self.step = step
        self.rows_total = rows_total

    def __getitem__(self, name):
        return self.cols[name]


def read_preamble(path):
    meta = {}
    skip = 0
    with open(path, 'r', newline='', encoding='utf-8') as f:
        for line in f:
            skip += 1
            s = line.strip()
            if not s:
                continue
            if s.startswith('#'):
                body = s[1:].strip()
                if ':' in body:
                    key, value = body.split(':', 1)
                    meta[key.strip()] = value.strip()
                continue
            return meta, [h.strip() for h in next(csv.reader([s]))], skip
    raise InputError(f'{path}: no header row')


def count_newlines(path):
    n = 0
    last = b'\n'
    with open(path, 'rb') as f:
        for chunk in iter(lambda: f.read(1 << 24), b''):
            n += chunk.count(b'\n')
            last = chunk[-1:]
    return n + (0 if last == b'\n' else 1)


def read_table(path, wanted, max_points):
    """wanted(header) -> list of numeric column names (may raise InputError for missing ones)."""
    if not os.path.exists(path):
        raise InputError(f'{path}: no such file')
    if not os.path.isfile(path):
        raise InputError(f'{path}: not a regular file')
    try:
        meta, header, skip = read_preamble(path)
        numeric = wanted(path, header)
        rows_total = max(count_newlines(path) - skip, 0)
        step = max(1, math.ceil(rows_total / max_points)) if max_points > 0 else 1
        with open(path, 'r', newline='', encoding='utf-8') as f:
            for _ in range(skip):
                f.readline()
            lines = list(itertools.islice(f, 0, None, step))
    except OSError as e:
        raise InputError(f'{path}: cannot read: {e.strerror}')
    except UnicodeDecodeError:
        raise InputError(f'{path}: not UTF-8 text')

    index = {name: i for i, name in enumerate(header)}
    usecols = [index[n] for n in numeric]
    has_phase = 'phase' in index
    codes = {}

    def code(v):
        return codes.setdefault(v.strip().strip('"'), len(codes))

    if has_phase:
        usecols.append(index['phase'])
    try:
        data = np.loadtxt(lines, delimiter=',', usecols=usecols, ndmin=2, comments='#',
                          converters={index['phase']: code} if has_phase else None,
                          encoding='utf-8')
    except (ValueError, IndexError):
        data = parse_slow(path, lines, header, usecols, numeric, has_phase, code, codes)
    cols = {name: data[:, i] for i, name in enumerate(numeric)}
    phase = None
    if has_phase:
        labels = np.array(sorted(codes, key=codes.get) or [''], dtype=object)
        phase = labels[data[:, -1].astype(np.int64)]
    if data.shape[0] == 0:
        raise InputError(f'{path}: no data rows')
    return Table(path, meta, header, cols, phase, step, rows_total)


def parse_slow(path, lines, header, usecols, numeric, has_phase, code, codes):
    """Fallback parser: empty numeric fields become NaN, bad fields are reported."""
    codes.clear()
    names = numeric + (['phase'] if has_phase else [])
    rows = []
    for rec in csv.reader(lines):
        if not rec or rec[0].lstrip().startswith('#'):
            continue
        if len(rec) < len(header):
            raise InputError(f'{path}: data row with {len(rec)} fields, header has {len(header)}')
        vals = []
        for ci, name in zip(usecols, names):
            field = rec[ci].strip()
            if name == 'phase':
                vals.append(code(field))
            elif field == '':
                vals.append(math.nan)
            else:
                try:
                    vals.append(float(field))
                except ValueError:
                    raise InputError(f"{path}: column '{name}': not a number: {field!r}")
        rows.append(vals)
    return np.array(rows, dtype=float).reshape(len(rows), len(usecols))


def require(path, header, names):
    have = set(header)
    for n in names:
        if n not in have:
            raise InputError(f"{path}: missing column '{n}'")
    return names


def recording_columns(path, header):
    have = set(header)
    require(path, header, ['t', 'm_x1'])
    n_act = 0
    while f'm_x{n_act + 1}' in have:
        n_act += 1
    names = ['t']
    for n in range(1, n_act + 1):
        names += [f'm_x{n}', f's_x{n}', f'm_f{n}', f's_f{n}']
    return require(path, header, names)


def modes_columns(path, header):
    have = set(header)
    require(path, header, ['t', 'm_X_a0'])
    n_modes = 0
    for name in mode_names(64):
        if f'm_X_{name}' not in have:
            break
        n_modes += 1
    modes = mode_names(n_modes)
    names = ['t']
    for side in 'ms':
        names += [f'{side}_X_{m}' for m in modes] + [f'{side}_F_{m}' for m in modes]
        names += [f'{side}_thd_x', f'{side}_thd_f']
        names += [f'{side}_cr_x_{m}' for m in modes] + [f'{side}_cr_f_{m}' for m in modes]
    return require(path, header, names)


# ----------------------------------------------------------------------------------------------
# plotting helpers


def phase_spans(t, phase):
    """Contiguous runs of equal labels as (t_start, t_end, label)."""
    if phase is None or len(t) == 0:
        return []
    change = np.flatnonzero(phase[1:] != phase[:-1]) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(t) - 1]])
    return [(float(t[s]), float(t[e]), str(phase[s])) for s, e in zip(starts, ends)
            if str(phase[s]) != '']


def phase_colour_map(spans):
    colours = {}
    extra = iter(itertools.cycle(EXTRA_PHASE_COLOURS))
    for _, _, label in spans:
        if label not in colours:
            colours[label] = PHASE_COLOURS.get(label.lower()) or next(extra)
    return colours


def shade(ax, spans, colours):
    for t0, t1, label in spans:
        ax.axvspan(t0, t1, facecolor=colours[label], alpha=0.55, linewidth=0, zorder=0)


def palette(n):
    cmap = plt.get_cmap('tab10' if n <= 10 else 'tab20')
    return [cmap(i % cmap.N) for i in range(n)]


def legend_above(ax, handles, max_per_row):
    """Legend outside the axes, just above its top edge, so it never covers data. Entries read
    row by row (matplotlib fills columns first, so the handles are reordered)."""
    n = len(handles)
    rows = math.ceil(n / max_per_row)
    ncol = math.ceil(n / rows)
    ordered = [handles[r * ncol + c] for c in range(ncol) for r in range(rows) if r * ncol + c < n]
    ax.legend(handles=ordered, loc='lower left', bbox_to_anchor=(0.0, 1.005), ncol=ncol, fontsize=8,
              frameon=False, handlelength=2.2, borderaxespad=0.2, columnspacing=1.4,
              handletextpad=0.5, borderpad=0.1, labelspacing=0.25)


def side_handles(master='master', slave='slave', slave_style='--'):
    return [Line2D([], [], color='0.2', lw=1.2, ls='-', label=master),
            Line2D([], [], color='0.2', lw=1.2, ls=slave_style, label=slave)]


def robust_ylim(ax, arrays, low=0.0, pct=99.5, caption=None):
    """Caps the y axis at 1.15 x the pct-th percentile so a few spikes do not flatten the rest.
    Returns a caption suffix describing the clipping, or ''."""
    vals = np.concatenate([a[np.isfinite(a)] for a in arrays]) if arrays else np.array([])
    if vals.size == 0:
        ax.set_ylim(low, 1.0)
        ax.text(0.5, 0.5, 'all values undefined (NaN)', transform=ax.transAxes, ha='center',
                va='center', fontsize=9, color='0.4')
        return ''
    top = float(np.percentile(vals, pct)) * 1.15
    vmax = float(vals.max())
    if vmax <= 0:
        ax.set_ylim(low, 1.0)
        return ''
    if not top > 0:
        top = vmax * 1.05
    if vmax <= top * 1.0001:
        ax.set_ylim(low, vmax * 1.05)
        return ''
    ax.set_ylim(low, top)
    return f'\n(y axis capped at {top:.3g}; max {vmax:.3g})'


def new_figure(title, spans, colours):
    """2x2 figure with a header (title, then the phase legend) above a constrained-layout grid."""
    fig, axs = plt.subplots(2, 2, figsize=FIGSIZE, sharex=True, layout='constrained')
    height_in = FIGSIZE[1]
    n_title_lines = title.count('\n') + 1
    title_in = n_title_lines * 12 * 1.3 / 72 + 0.08
    legend_in = 0.46 if colours else 0.0
    top = 1.0 - (title_in + legend_in + 0.04) / height_in
    fig.get_layout_engine().set(rect=(0.0, 0.0, 1.0, top), h_pad=0.06, w_pad=0.06, hspace=0.04,
                                wspace=0.03)
    fig.text(0.5, 1.0 - 0.04 / height_in, title, ha='center', va='top', fontsize=12)
    if colours:
        handles = [Patch(facecolor=colours[lbl], alpha=0.55, edgecolor='0.6', linewidth=0.5, label=lbl)
                   for lbl in colours]
        fig.legend(handles=handles, loc='lower center', bbox_to_anchor=(0.5, top), ncol=len(handles),
                   fontsize=9, frameon=False, title='phase (shaded spans)', title_fontsize=9,
                   handlelength=1.6, columnspacing=1.2, borderaxespad=0.1)
    for ax in axs.flat:
        shade(ax, spans, colours)
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.tick_params(labelbottom=True)
    return fig, axs


def set_caption(ax, text):
    ax.set_xlabel(f'Time [s]\n{text}', fontsize=10)


# ----------------------------------------------------------------------------------------------
# figures


def plot_fig6(rec, mod, modes, spans, colours, title, out_path):
    t = rec['t']
    n_act = sum(1 for c in rec.cols if c.startswith('m_x'))
    act_col = palette(n_act)
    mode_col = palette(len(modes))
    fig, axs = new_figure(title, spans, colours)
    (ax_a, ax_b), (ax_c, ax_d) = axs
    for n in range(1, n_act + 1):
        c = act_col[n - 1]
        ax_a.plot(t, rec[f'm_x{n}'] * 1e3, color=c, lw=0.9, ls='-')
        ax_a.plot(t, rec[f's_x{n}'] * 1e3, color=c, lw=0.9, ls='--')
        ax_b.plot(t, rec[f'm_f{n}'], color=c, lw=0.9, ls='-')
        ax_b.plot(t, -rec[f's_f{n}'], color=c, lw=0.9, ls='--')
    act_handles = [Line2D([], [], color=act_col[n], lw=1.5, label=f'#{n + 1}') for n in range(n_act)]
    legend_above(ax_a, act_handles + side_handles(), max_per_row=8)
    legend_above(ax_b, act_handles + side_handles('master $f_m$', 'slave $-f_s$'), max_per_row=7)
    ax_a.set_ylabel('Position $x_n$ [mm]')
    ax_b.set_ylabel('Force [N]\nmaster $f_m$, slave $-f_s$')
    set_caption(ax_a, '(a) Position of each actuator (master solid, slave dashed)')
    set_caption(ax_b, '(b) Force of each actuator (slave plotted as $-f_s$)')

    tm = mod['t']
    for j, m in enumerate(modes):
        c = mode_col[j]
        ax_c.plot(tm, mod[f'm_X_{m}'] * 1e3, color=c, lw=0.9, ls='-')
        ax_c.plot(tm, mod[f's_X_{m}'] * 1e3, color=c, lw=0.9, ls='--')
        ax_d.plot(tm, mod[f'm_F_{m}'], color=c, lw=0.9, ls='-')
        ax_d.plot(tm, -mod[f's_F_{m}'], color=c, lw=0.9, ls='--')
    legend_above(ax_c, [Line2D([], [], color=mode_col[j], lw=1.5, label=mode_label('X', m))
                        for j, m in enumerate(modes)] + side_handles(), max_per_row=4)
    legend_above(ax_d, [Line2D([], [], color=mode_col[j], lw=1.5, label=mode_label('F', m))
                        for j, m in enumerate(modes)] + side_handles('master', 'slave $-F_s$'),
                 max_per_row=4)
    ax_c.set_ylabel('Position modal information $X$ [mm]')
    ax_d.set_ylabel('Force modal information [N]\nmaster $F_m$, slave $-F_s$')
    set_caption(ax_c, '(c) Position modal information (master solid, slave dashed)')
    set_caption(ax_d, '(d) Force modal information (slave plotted as $-F_s$)')
    lo = min(float(np.nanmin(t)), float(np.nanmin(tm)))
    hi = max(float(np.nanmax(t)), float(np.nanmax(tm)))
    ax_a.set_xlim(lo, hi)
    fig.savefig(out_path, dpi=DPI)
    plt.close(fig)


def plot_fig7(mod, modes, spans, colours, title, out_path):
    t = mod['t']
    mode_col = palette(len(modes))
    fig, axs = new_figure(title, spans, colours)
    (ax_a, ax_b), (ax_c, ax_d) = axs
    side_col = {'m': '#1f4e9c', 's': '#d62728'}
    for ax, q, name in ((ax_a, 'x', 'position'), (ax_b, 'f', 'force')):
        ax.plot(t, mod[f'm_thd_{q}'], color=side_col['m'], lw=1.6, ls='-', alpha=0.75)
        ax.plot(t, mod[f's_thd_{q}'], color=side_col['s'], lw=0.8, ls='--')
        note = robust_ylim(ax, [mod[f'm_thd_{q}'], mod[f's_thd_{q}']])
        if len(modes) <= 3:
            note += '\n(N <= 3: no higher-order modes, so THD is 0)'
        ax.set_ylabel(f'THD of {name} modes [-]')
        letter = 'a' if q == 'x' else 'b'
        set_caption(ax, f'({letter}) THD of spatial modal information of {name}{note}')
        legend_above(ax, [Line2D([], [], color=side_col['m'], lw=1.5, ls='-', label='master'),
                          Line2D([], [], color=side_col['s'], lw=1.2, ls='--', label='slave')], max_per_row=2)
    for ax, q, sym, name, letter in ((ax_c, 'x', 'X', 'position', 'c'), (ax_d, 'f', 'F', 'force', 'd')):
        for j, m in enumerate(modes):
            ax.plot(t, mod[f'm_cr_{q}_{m}'], color=mode_col[j], lw=0.7, ls=':', alpha=0.7)
            ax.plot(t, mod[f's_cr_{q}_{m}'], color=mode_col[j], lw=0.9, ls='-')
        ax.set_ylim(0.0, 1.05)
        ax.set_ylabel(f'Content rate of {name} modes [-]')
        set_caption(ax, f'({letter}) Content rate of spatial modal information of {name}')
        legend_above(ax, [Line2D([], [], color=mode_col[j], lw=1.5, label=mode_label('\\tilde{' + sym + '}', m))
                          for j, m in enumerate(modes)]
                     + side_handles('slave', 'master', slave_style=':'), max_per_row=4)
    ax_a.set_xlim(float(np.nanmin(t)), float(np.nanmax(t)))
    fig.savefig(out_path, dpi=DPI)
    plt.close(fig)


def default_title(rec):
    parts = [os.path.basename(rec.path)]
    scen = rec.meta.get('scenario')
    if scen:
        parts.append(f'scenario: {scen}')
    n_act = sum(1 for c in rec.cols if c.startswith('m_x'))
    parts.append(f'N = {n_act}')
    if rec.meta.get('angles_deg'):
        parts.append(f'angles: {rec.meta["angles_deg"]} deg')
    if rec.meta.get('rate_hz'):
        parts.append(f'{rec.meta["rate_hz"]} Hz')
    return '   |   '.join(parts)


def main():
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split('\n\n')[0])
    ap.add_argument('--recording', required=True, help='recording CSV (t, m_x{n}, s_x{n}, m_f{n}, s_f{n}, [phase])')
    ap.add_argument('--modes', required=True, help='modes CSV (t, [phase], {side}_X_*, _F_*, _thd_*, _cr_*)')
    ap.add_argument('--outdir', required=True, help='directory for the PNGs (created if missing)')
    ap.add_argument('--title', help='figure title (default: file name and metadata)')
    ap.add_argument('--max-points', type=int, default=20000,
                    help='maximum points per curve; every k-th row is plotted (default 20000)')
    args = ap.parse_args()

    try:
        rec = read_table(args.recording, recording_columns, args.max_points)
        mod = read_table(args.modes, modes_columns, args.max_points)
    except InputError as e:
        print(f'{PROG}: error: {e}', file=sys.stderr)
        return 2

    modes = mode_names(sum(1 for c in mod.cols if c.startswith('m_X_')))
    n_act = sum(1 for c in rec.cols if c.startswith('m_x'))
    if n_act != len(modes):
        print(f'{PROG}: warning: {args.recording} has {n_act} actuators but {args.modes} has '
              f'{len(modes)} modes', file=sys.stderr)

    spans_rec = phase_spans(rec['t'], rec.phase)
    spans_mod = phase_spans(mod['t'], mod.phase)
    spans6 = spans_rec or spans_mod
    spans7 = spans_mod or spans_rec
    colours = phase_colour_map(spans6 + spans7)

    try:
        os.makedirs(args.outdir, exist_ok=True)
    except OSError as e:
        print(f'{PROG}: error: {args.outdir}: cannot create directory: {e.strerror}', file=sys.stderr)
        return 2
    title = args.title if args.title is not None else default_title(rec)
    out6 = os.path.join(args.outdir, 'fig6_bilateral.png')
    out7 = os.path.join(args.outdir, 'fig7_indices.png')
    try:
        plot_fig6(rec, mod, modes, spans6, {k: colours[k] for k in dict.fromkeys(s[2] for s in spans6)},
                  title + '\nBilateral control and DFS modal decomposition', out6)
        print(out6)
        plot_fig7(mod, modes, spans7, {k: colours[k] for k in dict.fromkeys(s[2] for s in spans7)},
                  title + '\nTHD and content rate of spatial modal information', out7)
        print(out7)
    except OSError as e:
        print(f'{PROG}: error: {args.outdir}: cannot write: {e.strerror}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
