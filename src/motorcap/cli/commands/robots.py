"""``motorcap robots``, ``info`` and ``cache``: what robots and compiled code there are."""

from __future__ import annotations

import argparse

from motorcap.cli.caches import clear_caches, package_numba_caches
from motorcap.cli.output import print_json
from motorcap.dynamics.kernel_cache import cache_dir, cache_entries, unsafe_folder
from motorcap.report.info import format_info, robot_info
from motorcap.robots import builtin_robots, load_robot, menagerie_names, published_robots


def cmd_robots(args: argparse.Namespace) -> None:
    rows = [{"name": k, "description": v, "kind": "built-in", "path": None} for k, v in builtin_robots().items()]
    known = published_robots(installed_only=False)
    found = published_robots()
    rows += [{"name": k, "description": d, "kind": "published", "path": str(p)} for k, (d, p) in found.items()]
    missing = sorted(set(known) - set(found))
    if args.json:
        print_json({"robots": rows, "not_installed": missing})
        return
    width = max(10, *(len(str(r["name"])) for r in rows))
    for r in rows:
        print(f"{r['name']:{width}s} {r['description']}")
    menagerie = sorted(set(missing) & menagerie_names())
    others = sorted(set(missing) - set(menagerie))
    if others:
        print(f"(also by name once their packages are installed, pip install 'motorcap[robots]' for URDF or "
              f"'motorcap[mjcf]' and robosuite for MJCF: {', '.join(others)})")
    if menagerie:
        print(f"(and from a MuJoCo Menagerie checkout named by MENAGERIE_PATH: {', '.join(menagerie)})")


def cmd_cache(args: argparse.Namespace) -> None:
    if args.action == "clear":
        n, removed = clear_caches()
        out = {"removed_modules": n, "removed_compiled_files": removed, "folder": str(cache_dir())}
        print_json(out) if args.json else print(f"removed {n} generated kernel modules from {cache_dir()} and "
                                                f"{removed} compiled-code files of motorcap's own kernels")
        return
    entries = cache_entries()
    folder = cache_dir()
    size: int = sum(e["bytes"] for e in entries)
    versions: list[str] = sorted({e["motorcap_version"] for e in entries})
    compiled = len(package_numba_caches())
    info = {"folder": str(folder), "safe": unsafe_folder(folder) is None if folder.exists() else None,
            "modules": len(entries), "bytes": size, "versions": versions, "entries": entries,
            "package_compiled_files": compiled}
    if args.json:
        print_json(info)
        return
    stale = sum(e["stale"] for e in entries)
    print(f"generated kernels: {folder} ({len(entries)} modules, {size / 2**20:.1f} MiB with compiled code; "
          f"written by motorcap {', '.join(versions) or '-'})"
          + (f"; {stale} of them stale (numba source of an earlier motorcap, unused)" if stale else ""))
    problem = unsafe_folder(folder) if folder.exists() else None
    if problem:
        print(f"warning: not used: {problem}")
    print(f"motorcap's own compiled kernels: {compiled} files; `motorcap cache clear` "
          "removes both (they are rebuilt on the next run)")


def cmd_info(args: argparse.Namespace) -> None:
    robot = load_robot(args.robot, end_effector=args.ee)  # info shows every note itself
    info = robot_info(robot)
    if args.json:
        print_json(info)
    else:
        print(format_info(info))
