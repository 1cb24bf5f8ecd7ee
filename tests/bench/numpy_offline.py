#!/usr/bin/python3
"""Plain-numpy reference of the hapnet offline modal analysis (speed and correctness reference).

Reads a recording CSV (columns t, m_x{n}, s_x{n}, m_f{n}, s_f{n}, optional phase), applies the
DFS spatial modal decomposition of Shimono, Hatta and Motoi (2013) to every sample of both sides and
writes the modes CSV:

    t, [phase], then for side in m, s:
        {side}_X_{mode}..., {side}_F_{mode}..., {side}_thd_x, {side}_thd_f,
        {side}_cr_x_{mode}..., {side}_cr_f_{mode}...

Mode names are the first N of a0, a1, b1, a2, b2, ...  T_N^-1[k, n] (n = 1..N) is 1 for n = 1,
cos((n/2) theta_k) for even n and sin(floor(n/2) theta_k) for odd n > 1; T_N = inv(T_N^-1).
THD = sqrt(sum_{i>=2} R_ai^2 + R_bi^2) / sqrt(R_a0^2 + R_a1^2 + R_b1^2), NaN when the denominator is
below the floor. Content rate of mode j = |R_j| / sum_i |R_i|, NaN when the sum is below the floor.

Usage: numpy_offline.py --input REC.csv [--angles-deg a,b,c,...] --output OUT.csv
                        [--floor-x-m 1e-9] [--floor-f-n 0.05] [--digits 12]
Prints: numpy_offline: rows=R seconds=S rows_per_s=V compute_s=C
"""
import argparse
import csv
import math
import sys
import time

import numpy as np

PROG = 'numpy_offline.py'


class InputError(Exception):
    pass


def fail(msg):
    print(f'{PROG}: error: {msg}', file=sys.stderr)
    sys.exit(2)


def mode_names(n_modes):
    names = ['a0']
    order = 1
    while len(names) < n_modes:
        names.append(f'a{order}')
        if len(names) < n_modes:
            names.append(f'b{order}')
        order += 1
    return names[:n_modes]


def inverse_transform_matrix(theta_rad):
    """T_N^-1 of eq. (15)-(16): rows = actuators k, columns = modes n = 1..N."""
    theta = np.asarray(theta_rad, dtype=float)
    n_act = theta.size
    tinv = np.ones((n_act, n_act))
    for col in range(1, n_act):
        n = col + 1
        if n % 2 == 0:
            tinv[:, col] = np.cos((n // 2) * theta)
        else:
            tinv[:, col] = np.sin((n // 2) * theta)
    return tinv


def read_preamble(path):
    """Returns (metadata dict, header list, number of lines before the first data row)."""
    meta = {}
    skip = 0
    try:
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
                header = [h.strip() for h in next(csv.reader([s]))]
                return meta, header, skip
    except OSError as e:
        raise InputError(f'{path}: cannot read: {e.strerror}')
    raise InputError(f'{path}: no header row')


def load_columns(path, header, skip, numeric_names, string_name=None):
    """Loads the named numeric columns (float64 arrays) and optionally one string column.

    Fast path: np.loadtxt restricted to the needed columns, the string column mapped to integer
    codes by a converter. Fallback (empty fields, ragged rows): csv module, empty -> NaN."""
    index = {name: i for i, name in enumerate(header)}
    usecols = [index[n] for n in numeric_names]
    codes = {}
    converters = None
    if string_name is not None:
        usecols.append(index[string_name])
        converters = {index[string_name]: lambda v: codes.setdefault(v.strip(), len(codes))}
    try:
        data = np.loadtxt(path, delimiter=',', skiprows=skip, usecols=usecols,
                          converters=converters, encoding='utf-8', ndmin=2, comments='#')
    except (ValueError, IndexError):
        data = None
    if data is None:
        rows = []
        codes.clear()
        with open(path, 'r', newline='', encoding='utf-8') as f:
            for _ in range(skip):
                f.readline()
            for lineno, rec in enumerate(csv.reader(f), start=skip + 1):
                if not rec or rec[0].lstrip().startswith('#'):
                    continue
                if len(rec) < len(header):
                    raise InputError(f'{path}: line {lineno}: {len(rec)} fields, header has {len(header)}')
                vals = []
                for ci, name in zip(usecols, numeric_names + [string_name]):
                    field = rec[ci].strip()
                    if name == string_name:
                        vals.append(codes.setdefault(field, len(codes)))
                    elif field == '':
                        vals.append(math.nan)
                    else:
                        try:
                            vals.append(float(field))
                        except ValueError:
                            raise InputError(f"{path}: line {lineno}: column '{name}': not a number: {field!r}")
                rows.append(vals)
        data = np.array(rows, dtype=float).reshape(len(rows), len(usecols))
    cols = {name: data[:, i] for i, name in enumerate(numeric_names)}
    phase = None
    if string_name is not None:
        labels = np.array(sorted(codes, key=codes.get) or [''], dtype=object)
        phase = labels[data[:, -1].astype(np.int64)]
    return cols, phase


def modal_indices(modes, floor):
    """modes: (R, N). Returns thd (R,), content rates (R, N), NaN below the floor."""
    with np.errstate(invalid='ignore', divide='ignore'):
        fund = np.sqrt(np.einsum('ij,ij->i', modes[:, :3], modes[:, :3]))
        if modes.shape[1] > 3:
            harm = np.sqrt(np.einsum('ij,ij->i', modes[:, 3:], modes[:, 3:]))
        else:
            harm = np.zeros(modes.shape[0])
        thd = np.where(fund >= floor, harm / fund, np.nan)
        absm = np.abs(modes)
        total = absm.sum(axis=1)
        cr = absm / np.where(total >= floor, total, np.nan)[:, None]
    return thd, cr


def main():
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split('\n\n')[0])
    ap.add_argument('--input', required=True, help='recording CSV')
    ap.add_argument('--angles-deg', help='actuator angles theta_1..theta_N in degrees, comma separated '
                    '(default: the "# angles_deg:" metadata line)')
    ap.add_argument('--output', required=True, help='modes CSV to write')
    ap.add_argument('--floor-x-m', type=float, default=1e-9, help='position floor, m (default 1e-9)')
    ap.add_argument('--floor-f-n', type=float, default=0.05, help='force floor, N (default 0.05)')
    ap.add_argument('--digits', type=int, default=12, help='significant digits written (default 12)')
    args = ap.parse_args()

    t_start = time.perf_counter()
    try:
        meta, header, skip = read_preamble(args.input)
        angles_text = args.angles_deg if args.angles_deg is not None else meta.get('angles_deg')
        if angles_text is None:
            raise InputError(f'{args.input}: no --angles-deg given and no "# angles_deg:" metadata line')
        try:
            angles = [float(v) for v in angles_text.replace(' ', '').split(',') if v != '']
        except ValueError:
            raise InputError(f'bad angle list {angles_text!r}')
        n_act = len(angles)
        if n_act < 1:
            raise InputError('empty angle list')
        names = set(header)
        needed = ['t'] + [f'{side}_{q}{n}' for n in range(1, n_act + 1) for side in 'ms' for q in 'xf']
        missing = [c for c in needed if c not in names]
        if missing:
            raise InputError(f"{args.input}: missing column '{missing[0]}'"
                             + (f' (and {len(missing) - 1} more)' if len(missing) > 1 else '')
                             + f' for N={n_act} actuators')
        extra = f'm_x{n_act + 1}' in names
        if extra:
            print(f'{PROG}: warning: {args.input} has column m_x{n_act + 1} but {n_act} angles given; '
                  'extra actuators ignored', file=sys.stderr)
        has_phase = 'phase' in names
        cols, phase = load_columns(args.input, header, skip, needed, 'phase' if has_phase else None)
    except InputError as e:
        fail(str(e))

    rows = cols['t'].shape[0]
    tinv = inverse_transform_matrix(np.deg2rad(angles))
    if np.linalg.cond(tinv) > 1e12:
        fail(f'angles {angles_text} give a singular transformation matrix T_N^-1')
    tmat = np.linalg.inv(tinv)
    modes = mode_names(n_act)

    t_compute = time.perf_counter()
    out_cols = [cols['t']]            # list of 1-D column arrays, in output order
    out_names = ['t']
    for side in 'ms':
        x = np.column_stack([cols[f'{side}_x{n}'] for n in range(1, n_act + 1)])
        f = np.column_stack([cols[f'{side}_f{n}'] for n in range(1, n_act + 1)])
        xm = x @ tmat.T   # X = T_N x, one row per sample
        fm = f @ tmat.T
        thd_x, cr_x = modal_indices(xm, args.floor_x_m)
        thd_f, cr_f = modal_indices(fm, args.floor_f_n)
        out_cols += [xm[:, j] for j in range(n_act)] + [fm[:, j] for j in range(n_act)]
        out_cols += [thd_x, thd_f]
        out_cols += [cr_x[:, j] for j in range(n_act)] + [cr_f[:, j] for j in range(n_act)]
        out_names += ([f'{side}_X_{m}' for m in modes] + [f'{side}_F_{m}' for m in modes]
                      + [f'{side}_thd_x', f'{side}_thd_f']
                      + [f'{side}_cr_x_{m}' for m in modes] + [f'{side}_cr_f_{m}' for m in modes])
    compute_s = time.perf_counter() - t_compute

    num = f'%.{args.digits}g'
    if has_phase:
        out_names.insert(1, 'phase')
        out_cols.insert(1, phase)
        row_fmt = ','.join([num, '%s'] + [num] * (len(out_cols) - 2)) + '\n'
    else:
        row_fmt = ','.join([num] * len(out_cols)) + '\n'
    try:
        with open(args.output, 'w', newline='', encoding='utf-8') as fo:
            fo.write(','.join(out_names) + '\n')
            chunk = 50000
            for i in range(0, rows, chunk):
                lists = [c[i:i + chunk].tolist() for c in out_cols]
                fo.write(''.join([row_fmt % r for r in zip(*lists)]))
    except OSError as e:
        fail(f'{args.output}: cannot write: {e.strerror}')
    seconds = time.perf_counter() - t_start
    rate = rows / seconds if seconds > 0 else float('inf')
    print(f'numpy_offline: rows={rows} seconds={seconds:.3f} rows_per_s={rate:.0f} compute_s={compute_s:.4f}')


if __name__ == '__main__':
    main()
