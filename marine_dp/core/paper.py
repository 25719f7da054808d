# Copyright 2026 marine_dp authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The paper's printed Tables 1 and 2, and the comparison of results with them.

These are the paper's reported results (the reference a reproduction is judged by), not
parameters: its setup (M, D, gains, reference) lives in ``config/paper.yaml`` only.
"""

from marine_dp.core.simulation import DOF

#: The numbers printed in the paper (not results of this package): Table 1, per h and
#: DOF, (max of z1, L2 norm of z1).
PAPER_TABLE1 = {
    0: {'x': (1.0119, 0.6513), 'y': (0.5671, 0.6059), 'psi': (1.0, 0.3443)},
    1: {'x': (1.0117, 0.5108), 'y': (0.4274, 0.5233), 'psi': (1.0, 0.3224)},
    3: {'x': (1.0114, 0.4894), 'y': (0.3596, 0.4942), 'psi': (1.0, 0.3163)},
    5: {'x': (1.0112, 0.4805), 'y': (0.3305, 0.4784), 'psi': (1.0, 0.3133)},
}
#: Table 2, proposed controller (h = 5): (L2 of z1, L2 of tau) per DOF.
PAPER_TABLE2 = {'x': (0.4805, 29.1535), 'y': (0.4784, 113.0200), 'psi': (0.3133, 25.2283)}

#: Table 2, the comparison controller of Du et al. (2018) as the paper ran it: (L2 of z1,
#: L2 of tau) per DOF.  Compared with OUR RECONSTRUCTION of that controller (core/du2018.py).
PAPER_TABLE2_DU2018 = {'x': (0.4807, 56.7218), 'y': (0.5751, 199.7748),
                       'psi': (0.3200, 46.9422)}


def rel(ours, paper):
    """Relative difference (ours - paper) / |paper|."""
    return (ours - paper) / abs(paper)


def compare(results):
    """Build the comparison rows of Tables 1 and 2 from ``{h: metrics}``."""
    table1 = []
    for h, m in sorted(results.items()):
        for dof in DOF:
            row = {'h': h, 'dof': dof, 'max_z1': m[dof]['max_z1'], 'l2_z1': m[dof]['l2_z1'],
                   'l2_tau': m[dof]['l2_tau']}
            if h in PAPER_TABLE1:
                pmax, pl2 = PAPER_TABLE1[h][dof]
                row.update(paper_max_z1=pmax, paper_l2_z1=pl2,
                           rel_max_z1=rel(row['max_z1'], pmax), rel_l2_z1=rel(row['l2_z1'], pl2))
            table1.append(row)
    table2 = []
    if 5 in results:
        for dof in DOF:
            pz, pt = PAPER_TABLE2[dof]
            z, tau = results[5][dof]['l2_z1'], results[5][dof]['l2_tau']
            table2.append({'dof': dof, 'l2_z1': z, 'paper_l2_z1': pz, 'rel_l2_z1': rel(z, pz),
                           'l2_tau': tau, 'paper_l2_tau': pt, 'rel_l2_tau': rel(tau, pt)})
    return table1, table2


def compare_du2018(m):
    """Rows of Table 2 for the reconstruction of Du et al. (2018) from its ``metrics``."""
    rows = []
    for dof in DOF:
        pz, pt = PAPER_TABLE2_DU2018[dof]
        z, tau = m[dof]['l2_z1'], m[dof]['l2_tau']
        rows.append({'dof': dof, 'l2_z1': z, 'paper_l2_z1': pz, 'rel_l2_z1': rel(z, pz),
                     'l2_tau': tau, 'paper_l2_tau': pt, 'rel_l2_tau': rel(tau, pt)})
    return rows


def format_tables(table1, table2, table2_du2018=None):
    """Return Tables 1 and 2 as Markdown text."""
    lines = ['Table 1: max and L2 norm of z1 (ours | paper | relative difference)', '',
             '| h | DOF | max z1 | paper | rel. | L2 z1 | paper | rel. |',
             '|---|-----|--------|-------|------|-------|-------|------|']
    for r in table1:
        if 'paper_l2_z1' in r:
            lines.append(f"| {r['h']} | {r['dof']} | {r['max_z1']:.4f} | {r['paper_max_z1']:.4f}"
                         f" | {100 * r['rel_max_z1']:+.2f} % | {r['l2_z1']:.4f} | "
                         f"{r['paper_l2_z1']:.4f} | {100 * r['rel_l2_z1']:+.2f} % |")
        else:
            lines.append(f"| {r['h']} | {r['dof']} | {r['max_z1']:.4f} | - | - | "
                         f"{r['l2_z1']:.4f} | - | - |")
    for title, rows in (('Table 2, proposed controller (h = 5): L2 norms (ours | paper | rel.)',
                         table2),
                        ('Table 2, Du et al. (2018): OUR RECONSTRUCTION (core/du2018.py) | the '
                         "paper's run of the authors' controller | rel.", table2_du2018)):
        if not rows:
            continue
        lines += ['', title, '',
                  '| DOF | L2 z1 | paper | rel. | L2 tau | paper | rel. |',
                  '|-----|-------|-------|------|--------|-------|------|']
        for r in rows:
            lines.append(f"| {r['dof']} | {r['l2_z1']:.4f} | {r['paper_l2_z1']:.4f} | "
                         f"{100 * r['rel_l2_z1']:+.2f} % | {r['l2_tau']:.4f} | "
                         f"{r['paper_l2_tau']:.4f} | {100 * r['rel_l2_tau']:+.2f} % |")
    return '\n'.join(lines)
