#!/usr/bin/env python3
"""Lists the longest function bodies in the C++ sources under the given folders (default:
libtraversable): lines from the opening to the closing brace, lambdas counted with the function
that holds them. A brace-matching scan, not a parser: good enough for this tree's style.

  python3 scripts/function-lengths.py [--top N] [--max LINES] [FOLDER ...]

--max: exit 1 when a function is longer (issue 15: none over ~150 lines in libtraversable/).
"""
import argparse, re, pathlib

def strip(src):
    # comments, strings and char literals -> spaces (newlines kept)
    out = re.sub(r'//[^\n]*|/\*.*?\*/|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'',
                 lambda m: re.sub(r'[^\n]', ' ', m.group(0)), src, flags=re.S)
    return re.sub(r'^\s*#[^\n]*', '', out, flags=re.M)

def functions(path):
    s = strip(path.read_text())
    stack = []  # (kind, start_line, name)
    last = 0
    res = []
    line = 1
    for i, ch in enumerate(s):
        if ch == '\n':
            line += 1
        elif ch == '{':
            head = s[last:i]
            in_fn = any(k == 'fn' for k, _, _ in stack)
            h = ' '.join(head.split())
            kind = 'blk'
            if not in_fn and ')' in h and not re.match(r'^(namespace|class|struct|enum|union|extern)\b', h) \
                    and not re.search(r'=\s*$', h):
                kind = 'fn'
            name = ''
            if kind == 'fn':
                m = re.search(r'([~\w:<>]+(?:operator\s*[^\s(]+)?)\s*\(', h)
                name = m.group(1) if m else h[:60]
            stack.append((kind, line, name))
            last = i + 1
        elif ch == '}':
            if stack:
                kind, start, name = stack.pop()
                if kind == 'fn':
                    res.append((line - start + 1, name, start))
            last = i + 1
        elif ch == ';':
            last = i + 1
    return res

ap = argparse.ArgumentParser()
ap.add_argument('--top', type=int, default=25)
ap.add_argument('--max', type=int, default=0)
ap.add_argument('folders', nargs='*', default=['libtraversable'])
args = ap.parse_args()
allf = []
for r in args.folders:
    for p in sorted(pathlib.Path(r).rglob('*')):
        if p.suffix in ('.cpp', '.hpp', '.h', '.cc'):
            for n, name, start in functions(p):
                allf.append((n, f'{p}:{start}', name))
allf.sort(reverse=True)
for n, where, name in allf[:args.top]:
    print(f'{n:5d}  {where}  {name}')
if args.max:
    over = [f for f in allf if f[0] > args.max]
    print(f'{len(over)} function(s) over {args.max} lines')
    raise SystemExit(1 if over else 0)
