"""Seeded closed-loop campaigns of ``lbcbf.SafetyFilter`` on the MuJoCo
plants, filtered (told nothing, told the identified timing, and with the
model-error margin) and unfiltered: the rover in generated rooms and on
map_server maps, the multirotor in the paper's four V-A worlds. Writes a JSON summary and a Markdown table; exits non-zero if a
filtered configuration that claims safety makes contact.

    python sim/mujoco/campaign.py --episodes 200 --ablation-episodes 50 --maps $MAPS \
        --out docs/generated/mujoco
    python sim/mujoco/campaign.py --episodes 2 --ablation-episodes 1 --seconds 15 \
        --maps $MAPS --out target/ci-mujoco                     # the CI size
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import pathlib
import sys
import tempfile

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from lbcbf_mujoco import maps, multirotor_loop, node_loop, rover_loop  # noqa: E402

# what identify.py measures on the default plant (sim/mujoco/identify.py;
# docs/mujoco.md): the told delay and lag, and the model-error bound
IDENTIFIED = pathlib.Path(__file__).resolve().parent / "identified.json"


def told_configs(ident: dict) -> dict[str, rover_loop.Told | None]:
    """The rover's configurations from ``identified.json``'s ``rover``."""
    ident = ident["rover"]
    t = ident["told"]
    slew = ident["slew"]
    bound = tuple(ident["residual"]["bound"])
    return {
        "unfiltered": None,
        # sampled at the control rate, told no delay, no lag, no margin
        "untold": rover_loop.Told(),
        "timing": rover_loop.Told(delay=t["delay"], lag=t["lag"], slew=slew),
        "timing+margin": rover_loop.Told(delay=t["delay"], lag=t["lag"], slew=slew, model_error=bound),
        # and the walkers' top speed: the returns the map does not explain
        # grown by how far a walker gets while the robot brakes; where a
        # scan leaves no input that meets the condition, the robot brakes
        "timing+margin+walkers": rover_loop.Told(
            delay=t["delay"], lag=t["lag"], slew=slew, model_error=bound, person_speed=rover_loop.WALKER_SPEED[1], fallback="brake"
        ),
    }


def multirotor_configs(ident: dict) -> dict[str, multirotor_loop.Told | None]:
    """The multirotor's: the paper's continuous-time filter run at 200 Hz
    (told nothing), the sampled-data filter at the identified rate and
    motor lag, and with the model-error margin."""
    ident = ident["multirotor"]
    t = ident["told"]
    bound = tuple(ident["residual"]["bound"])
    return {
        "unfiltered": None,
        "untold": multirotor_loop.Told(rate_hz=200.0),
        "timing": multirotor_loop.Told(rate_hz=t["rate_hz"], lag=t["lag"]),
        "timing+margin": multirotor_loop.Told(rate_hz=t["rate_hz"], lag=t["lag"], model_error=bound),
    }


_PAPER_WORLDS: dict = {}


def _multirotor_job(args):
    name, told, seed, seconds = args
    index = 1 + seed % 4
    if index not in _PAPER_WORLDS:
        _PAPER_WORLDS[index] = multirotor_loop.PaperWorld(index)
    pw = _PAPER_WORLDS[index]
    e = multirotor_loop.run(pw, told or multirotor_loop.Told(rate_hz=200.0), seed, filtered=told is not None, seconds=seconds)
    return "multirotor/paper-V-A", name, dataclasses.asdict(e)


def _world(spec: str, tmp: pathlib.Path, maps_dir: pathlib.Path | None, seed: int):
    if spec == "rooms":
        return rover_loop.room(seed, tmp)
    m = maps.load(maps_dir / f"{spec}.yaml")
    return str(maps_dir / f"{spec}.yaml"), maps.interior_boxes(m)


_MAP_FILTERS: dict = {}


def _job(args):
    if args[0] == "multirotor":
        return _multirotor_job(args[1:])
    (spec, planner, people, looks), name, told, seed, tmp, maps_dir, seconds = args
    yaml_path, boxes = _world(spec, pathlib.Path(tmp), maps_dir, seed)
    key = (yaml_path, name)
    if spec == "rooms" or key not in _MAP_FILTERS:
        # a shared map's W(q) is built once per worker and configuration
        _MAP_FILTERS[key] = rover_loop.MapFilter(yaml_path, told or rover_loop.Told())
    mf = _MAP_FILTERS[key]
    e = rover_loop.run(
        mf, boxes, seed, filtered=told is not None, seconds=seconds, planner=planner, people=people, scan=people > 0, looks=looks
    )
    family = f"{spec}/{planner}" + (f"+{people} people" if people else "") + ("" if looks or not people else " who do not look")
    return family, name, dataclasses.asdict(e)


def _node_row(e, seconds: float) -> dict:
    """A node episode in the campaign's row format (the node reports no
    per-step guarantee here; its stops after the first second are
    counted instead)."""
    return {
        "seed": e.seed,
        "filtered": True,
        "contact_time": e.contact_time,
        "contact_speed": 0.0 if e.contact_time is None else e.max_speed,
        "min_clearance": e.min_clearance,
        "min_h": e.min_h,
        "goals": e.goals,
        "duration": e.seconds,
        "input_variation": float("nan"),
        "fallbacks": 0,
        "unguaranteed": 0,
        "cmd_vel_rate": e.cmd_vel / seconds,
        "stop_reasons": list(e.stop_reasons),
    }


# a contact with the robot slower than this is a contact at rest [m/s]
AT_REST = 0.02


def summarize(rows: list[dict]) -> dict:
    n = len(rows)
    contacts = [r for r in rows if r["contact_time"] is not None]
    return {
        "episodes": n,
        "contacts": len(contacts),
        "contacts_moving": sum(r["contact_speed"] > AT_REST for r in contacts),
        # of those, with a walker who came into view too late to stop for
        "contacts_moving_unseen": sum(r["contact_speed"] > AT_REST and r.get("contact_unseen", False) for r in contacts),
        "h_negative": sum(r["min_h"] < 0 for r in rows),
        "min_h": min(r["min_h"] for r in rows),
        "min_clearance_m": min(r["min_clearance"] for r in rows),
        "goals": sum(r["goals"] for r in rows),
        "input_variation_median": float(np.median([r["input_variation"] for r in rows])),
        **(
            {"cmd_vel_rate_min": min(r["cmd_vel_rate"] for r in rows), "stop_reasons": sorted({x for r in rows for x in r["stop_reasons"]})}
            if rows and "cmd_vel_rate" in rows[0]
            else {}
        ),
        "unguaranteed_steps": sum(r["unguaranteed"] for r in rows),
    }


def _command(args) -> str:
    """The command line that wrote a campaign, as the docs name it."""
    cmd = f"python sim/mujoco/campaign.py --episodes {args.episodes}"
    if args.ablation_episodes is not None:
        cmd += f" --ablation-episodes {args.ablation_episodes}"
    cmd += " --maps $MAPS" if args.maps else ""  # the folder of maps, as the docs name it
    if args.map_episodes is not None:
        cmd += f" --map-episodes {args.map_episodes}"
    if args.seconds != 25.0:
        cmd += f" --seconds {args.seconds:g}"
    if args.oblivious_episodes is not None:
        cmd += f" --oblivious-episodes {args.oblivious_episodes}"
    if args.multirotor_episodes is not None:
        cmd += f" --multirotor-episodes {args.multirotor_episodes}"
    if args.node is not None:
        cmd += f" --node {args.node} --node-episodes {args.node_episodes}"
        if args.node_seconds != 20.0:
            cmd += f" --node-seconds {args.node_seconds:g}"
    return cmd + f" --out {args.out}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=200, help="per family, unfiltered and with the margin")
    ap.add_argument("--ablation-episodes", type=int, default=None, help="per family, untold and timing only (default: --episodes)")
    ap.add_argument("--maps", type=pathlib.Path, default=None, help="folder with turtlebot3_world.yaml and depot.yaml")
    ap.add_argument("--map-episodes", type=int, default=None, help="per map (default: --episodes)")
    ap.add_argument("--seconds", type=float, default=25.0)
    ap.add_argument("--identified", type=pathlib.Path, default=IDENTIFIED)
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("target/mujoco"))
    ap.add_argument("--oblivious-episodes", type=int, default=None, help="per family with walkers who do not look (default: --episodes)")
    ap.add_argument("--multirotor-episodes", type=int, default=None, help="in the four V-A worlds (default: --episodes)")
    ap.add_argument("--node", default=None, help="an lbcbf-node binary: also run it in the loop (real time, after the rest)")
    ap.add_argument("--node-episodes", type=int, default=30)
    ap.add_argument("--node-seconds", type=float, default=20.0)
    ap.add_argument("--jobs", type=int, default=multiprocessing.cpu_count())
    args = ap.parse_args()
    ident = json.loads(args.identified.read_text())
    configs = told_configs(ident)
    # (map, planner, walkers, whether they look): the walkers come with the
    # LiDAR layer; planners: straight at obstacles, A* paths, random
    # waypoints
    k = args.map_episodes or args.episodes
    with_people = [("rooms", "astar", 2, args.episodes)]
    if args.maps is not None:
        with_people += [("turtlebot3_world", "straight", 2, k), ("depot", "waypoints", 3, k)]
    families = [(("rooms", "straight", 0, True), args.episodes)]
    families += [((spec, planner, people, True), n) for spec, planner, people, n in with_people]
    oblivious = args.oblivious_episodes if args.oblivious_episodes is not None else args.episodes
    families += [((spec, planner, people, False), min(n, oblivious)) for spec, planner, people, n in with_people]
    ablation = args.ablation_episodes if args.ablation_episodes is not None else args.episodes

    def count(name, n):
        return n if name in ("unfiltered", "timing+margin", "timing+margin+walkers") else min(n, ablation)

    def runs(fam, name):
        # the walkers' bound acts on the LiDAR layer: families with walkers;
        # walkers who do not look: the walkers' configuration only
        if name == "timing+margin+walkers":
            return fam[2] > 0
        return fam[3]

    tmp = tempfile.mkdtemp()
    jobs = [
        (fam, name, told, seed, tmp, args.maps, args.seconds)
        for fam, n in families
        for name, told in configs.items()
        if runs(fam, name)
        for seed in range(count(name, n))
    ]
    mr = args.multirotor_episodes if args.multirotor_episodes is not None else args.episodes
    jobs += [
        ("multirotor", name, told, seed, args.seconds)
        for name, told in multirotor_configs(ident).items()
        for seed in range(count(name, mr))
    ]
    with multiprocessing.Pool(args.jobs) as pool:
        results = pool.map(_job, jobs, chunksize=4)
    table: dict = {}
    for family, name, row in results:
        table.setdefault(family, {}).setdefault(name, []).append(row)
    if args.node is not None:
        rows = []
        for seed in range(args.node_episodes):
            yaml_path, boxes = rover_loop.room(seed, pathlib.Path(tmp))
            e = node_loop.run(args.node, yaml_path, boxes, seed, ident, seconds=args.node_seconds)
            rows.append(_node_row(e, args.node_seconds))
        table["rooms/straight, lbcbf-node over Zenoh"] = {"timing+margin": rows}
    summary = {
        "identified": {
            plant: {"told": ident[plant]["told"], "model_error": ident[plant]["residual"]["bound"]} for plant in ident
        },
        "seconds": args.seconds,
        "families": {fam: {name: summarize(rows) for name, rows in by.items()} for fam, by in table.items()},
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "campaign.json").write_text(json.dumps(summary, indent=2))
    lines = [
        "| family | filter | episodes | contacts (robot moving; walker seen too late) | episodes with h < 0 | min h | min clearance [m] | goals | input variation [1/s] | steps without guarantee |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for fam, by in summary["families"].items():
        for name, s in by.items():
            lines.append(
                f"| {fam} | {name} | {s['episodes']} | {s['contacts']} ({s['contacts_moving']}; {s['contacts_moving_unseen']}) | {s['h_negative']} | {s['min_h']:.2e} | "
                f"{s['min_clearance_m']:.3f} | {s['goals']} | {s['input_variation_median']:.2f} | {s['unguaranteed_steps']} |"
            )
    (args.out / "campaign.md").write_text("\n".join(lines) + f"\n\nWritten by `{_command(args)}`.\n")
    print("\n".join(lines))
    # the claims: with the identified timing and the margin, no contact at
    # all without walkers; told the walkers' top speed as well, no contact
    # with walkers who look, and none while the robot moves with walkers
    # who do not (one may walk into a robot at rest: passive safety),
    # unless the walker came into view later than the robot's stopping time
    # before the contact (the walk margin assumes the walker in view).
    # Untold the walkers' speed nothing is claimed around them.
    bad = [
        f"{fam} {name}: {s['contacts']} contacts, {s['contacts_moving']} while moving"
        for fam, by in summary["families"].items()
        for name, s in by.items()
        if (name == "timing+margin" and "people" not in fam and s["contacts"] > 0)
        or (name == "timing+margin+walkers" and "do not look" not in fam and s["contacts"] > 0)
        or (name == "timing+margin+walkers" and s["contacts_moving"] - s["contacts_moving_unseen"] > 0)
    ]
    if bad:
        sys.exit("contact under the filter told the identified plant: " + "; ".join(bad))


if __name__ == "__main__":
    main()
