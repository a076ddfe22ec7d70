"""Reruns the football's breakdowns and timeouts and the steamed bun's breakdowns of a sweep
results file (out/pickup_sweep_v4/results.csv) with another binary; writes
/tmp/rerun_fb6.csv (old and new outcome per case).

    python3 bench/pickup_sweep_rerun.py target/release/softgrasp
"""
import csv, subprocess, json, sys, time, os
rows = list(csv.DictReader(open('out/pickup_sweep_v4/results.csv')))
out = open('/tmp/rerun_fb6.csv', 'w', newline='')
w = csv.DictWriter(out, ['object', 'edge', 'tets', 'mu', 'R', 'old', 'old_detail', 'new', 'detail', 'depth_mm', 'wall'])
w.writeheader()
sel = [r for r in rows if r['object'] == 'football' and r['outcome'] in ('solver_breakdown', 'timeout')] + [r for r in rows if r['object'] == 'steamed-bun' and r['outcome'] == 'solver_breakdown']
print(len(sel), 'cases', flush=True)
for r in sel:
    cmd = [sys.argv[1], 'pickup', '--object', r['object'], '--edge', r['edge'], '--mu', r['mu'], '--radius', r['R'], '--no-margins', '--json', '/tmp/rf6.json', '--quiet']
    t = time.time()
    if os.path.exists('/tmp/rf6.json'): os.remove('/tmp/rf6.json')
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        p.communicate(timeout=120)
        d = json.load(open('/tmp/rf6.json'))['results']
        new = 'lifted' if d.get('success') else d['reason']['reason']
        det = '' if d.get('success') else ('; '.join('%s=%s' % (k, v) for k, v in d['reason'].items() if k != 'reason'))[:120]
        dep = d.get('squeeze_depth')
        dep = '' if dep is None else '%.2f' % (1e3 * dep)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, 9); p.communicate()
        new, det, dep = 'timeout', '', ''
    w.writerow(dict(object=r['object'], edge=r['edge'], tets=r['tets'], mu=r['mu'], R=r['R'], old=r['outcome'], old_detail=r['detail'][:120], new=new, detail=det, depth_mm=dep, wall='%.1f' % (time.time() - t)))
    out.flush()
    print(r['object'], r['edge'], r['mu'], r['R'], r['outcome'], '->', new, det[:80], '%.1f s' % (time.time() - t), flush=True)
