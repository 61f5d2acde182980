"""Generated rooms (`ubnav scenario generate`): shelves, mazes, forests of poles and rooms with
doors, each with a start and targets that need a route round the obstacles.

A layout is drawn from its seed alone (``random.Random(seed)``: same seed, same file). The
core checks each candidate: the file must load, and the planner's sphere must reach every
target along a route clearly longer than the straight line (the geodesic guide of
``scenario_routes``); candidates that fail are redrawn from the next seed of the same stream.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass, field

from ubnav._core import Scenario, ScenarioError, scenario_routes

LAYOUTS = ("shelves", "maze", "forest", "rooms")

#: Flying altitude of the start (m), the paper's.
START_ALTITUDE = 0.7
#: Targets lie on the floor, at the paper's height.
TARGET_HEIGHT = 0.15
#: Clear passages between obstacles (m): twice the paper's largest gap, so that the 0.6 m
#: sphere of the UAV passes with the belief's spread around it.
PASSAGE = 1.4
#: A target's straight line from the start must be blocked, and its route at least this much
#: longer (m): a way round, not a straight flight. Round a pole of the forest the way is
#: shorter than round a wall.
DETOUR_M = {"shelves": 1.0, "maze": 1.0, "rooms": 1.0, "forest": 0.3}
#: The UAV's collision radius in the defaults (m), for the quick test of the straight line.
RADIUS = 0.3
#: Wall thickness (m).
WALL = 0.15
#: Candidate layouts drawn before giving up.
MAX_TRIES = 200


@dataclass
class Box:
    name: str
    min: tuple[float, float, float]
    max: tuple[float, float, float]
    tags: list[dict] = field(default_factory=list)


@dataclass
class Layout:
    boxes: list[Box]
    start: tuple[float, float, float]
    #: Candidate target places (x, y), in order of preference.
    targets: list[tuple[float, float]]
    notes: str


def _r(v: float) -> float:
    return round(v, 2)


def _shelves(rng: random.Random, size: tuple[float, float, float]) -> Layout:
    """Full-height shelf rows across the room, each with one gap at alternating ends (an
    S-shaped route), and a few low boxes in the aisles that can be overflown."""
    x, y, z = size
    depth = rng.uniform(0.4, 0.6)
    aisle = rng.uniform(PASSAGE + 0.3, PASSAGE + 0.9)
    rows = max(1, int((y - 1.5) // (depth + aisle)))
    boxes, aisles = [], [(0.0, 1.2)]
    yy = 1.2 + rng.uniform(0.2, 0.5)
    left_gap = rng.random() < 0.5
    for i in range(rows):
        if yy + depth > y - 0.8:
            break
        gap = rng.uniform(PASSAGE, PASSAGE + 0.5)
        lo, hi = (gap, x) if left_gap else (0.0, x - gap)
        boxes.append(Box(f"shelf-{i + 1}", (_r(lo), _r(yy), 0.0), (_r(hi), _r(yy + depth), z)))
        aisles.append((yy + depth, min(y, yy + depth + aisle)))
        yy += depth + aisle
        left_gap = not left_gap
    start = (_r(x / 2 + rng.uniform(-0.3, 0.3)), 0.6, START_ALTITUDE)
    targets = [(_r(rng.uniform(0.6, x - 0.6)), _r((a + b) / 2)) for a, b in aisles[1:] for _ in range(3)]
    rng.shuffle(targets)
    return Layout(boxes, start, targets, f"{len(boxes)} full-height shelf rows {depth:.2f} m deep, aisles {aisle:.2f} m wide, one gap per row at alternating ends")


def _maze(rng: random.Random, size: tuple[float, float, float]) -> Layout:
    """A perfect maze (a random spanning tree of a grid of cells, by depth-first search) of
    full-height walls."""
    x, y, z = size
    cell = PASSAGE + WALL + 0.4
    nx, ny = max(2, int(x // cell)), max(2, int(y // cell))
    cx, cy = x / nx, y / ny
    # Walls between horizontally adjacent cells (vertical walls) and vertically adjacent ones.
    open_walls: set[tuple[int, int, int, int]] = set()
    seen, stack = {(0, 0)}, [(0, 0)]
    while stack:
        i, j = stack[-1]
        options = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)) if 0 <= i + di < nx and 0 <= j + dj < ny and (i + di, j + dj) not in seen]
        if not options:
            stack.pop()
            continue
        n = rng.choice(options)
        open_walls.add((min(i, n[0]), min(j, n[1]), max(i, n[0]), max(j, n[1])))
        seen.add(n)
        stack.append(n)
    boxes = []
    h = WALL / 2
    for i in range(nx):
        for j in range(ny):
            if i + 1 < nx and (i, j, i + 1, j) not in open_walls:
                boxes.append(Box(f"wall-{len(boxes) + 1}", (_r((i + 1) * cx - h), _r(j * cy - h if j else 0.0), 0.0), (_r((i + 1) * cx + h), _r(min(y, (j + 1) * cy + h)), z)))
            if j + 1 < ny and (i, j, i, j + 1) not in open_walls:
                boxes.append(Box(f"wall-{len(boxes) + 1}", (_r(i * cx - h if i else 0.0), _r((j + 1) * cy - h), 0.0), (_r(min(x, (i + 1) * cx + h)), _r((j + 1) * cy + h), z)))
    start = (_r(cx / 2), _r(cy / 2), START_ALTITUDE)
    targets = [(_r((i + 0.5) * cx), _r((j + 0.5) * cy)) for i in range(nx) for j in range(ny) if (i, j) != (0, 0)]
    rng.shuffle(targets)
    return Layout(boxes, start, targets, f"a {nx} × {ny} maze of {cx:.2f} × {cy:.2f} m cells, full-height walls {WALL} m thick")


def _forest(rng: random.Random, size: tuple[float, float, float]) -> Layout:
    """Many full-height poles, at least a passage apart, and a few low bushes to overfly,
    between a start at one end and targets at the other."""
    x, y, z = size
    boxes: list[Box] = []
    start = (_r(rng.uniform(1.0, x - 1.0)), 0.6, START_ALTITUDE)
    spots: list[tuple[float, float, float]] = []
    for _ in range(400):
        w = rng.uniform(0.3, 0.7)
        px, py = rng.uniform(0.0, x - w), rng.uniform(1.6, y - 0.6 - w)
        if all(abs(px + w / 2 - qx) > (w + qw) / 2 + PASSAGE * 0.8 or abs(py + w / 2 - qy) > (w + qw) / 2 + PASSAGE * 0.8 for qx, qy, qw in spots):
            spots.append((px + w / 2, py + w / 2, w))
            low = rng.random() < 0.2
            kind = "bush" if low else "pole"
            boxes.append(Box(f"{kind}-{len(boxes) + 1}", (_r(px), _r(py), 0.0), (_r(px + w), _r(py + w), 0.6 if low else z)))
    # Targets just behind poles, as seen from the start: the straight line is blocked.
    poles = [b for b in boxes if b.max[2] == z]
    rng.shuffle(poles)
    targets = []
    for b in poles:
        bx, by = (b.min[0] + b.max[0]) / 2, (b.min[1] + b.max[1]) / 2
        dx, dy = bx - start[0], by - start[1]
        d = max((dx * dx + dy * dy) ** 0.5, 1e-6)
        behind = (b.max[0] - b.min[0]) / 2 + 0.35
        targets.append((_r(bx + dx / d * behind), _r(by + dy / d * behind)))
    return Layout(boxes, start, targets, f"{len(poles)} full-height poles and {len(boxes) - len(poles)} bushes 0.6 m high, at least {PASSAGE * 0.8:.2f} m apart")


def _rooms(rng: random.Random, size: tuple[float, float, float], tags: bool) -> Layout:
    """A grid of rooms divided by full-height walls, one door in each wall segment between
    neighbouring rooms (some left shut so the way winds); with tags, an AR tag beside each
    door on both faces of its wall."""
    x, y, z = size
    nx, ny = max(1, int(x // 3.5)), max(2, int(y // 3.5))
    cx, cy = x / nx, y / ny
    door = rng.uniform(PASSAGE, PASSAGE + 0.4)
    h = WALL / 2
    boxes: list[Box] = []
    tag_id = 1

    def wall(lo: tuple[float, float], hi: tuple[float, float], axis: int, door_at: float | None) -> None:
        nonlocal tag_id
        along = lo[axis], hi[axis]
        pieces = [(along[0], along[1])] if door_at is None else [(along[0], door_at - door / 2), (door_at + door / 2, along[1])]
        for a, b in pieces:
            if b - a < 0.05:
                continue
            mn, mx = list(lo), list(hi)
            mn[axis], mx[axis] = a, b
            box = Box(f"wall-{len(boxes) + 1}", (_r(mn[0]), _r(mn[1]), 0.0), (_r(mx[0]), _r(mx[1]), z))
            if tags and door_at is not None:
                across = 1 - axis
                near = b if a < door_at else a
                offset = -0.3 if a < door_at else 0.3
                for face, at in ((f"-{'xy'[across]}", box.min[across]), (f"+{'xy'[across]}", box.max[across])):
                    centre = [0.0, 0.0, 1.0]
                    centre[axis] = _r(near + offset)
                    centre[across] = at
                    box.tags.append({"id": tag_id, "face": face, "center": tuple(centre)})
                    tag_id += 1
            boxes.append(box)

    # Walls between rows of rooms (along x) and between columns (along y), a door in each
    # segment; of the segments between rows, doors are left out so that only one per wall row
    # stays open, at alternating ends.
    for j in range(1, ny):
        open_i = rng.randrange(nx)
        for i in range(nx):
            at = rng.uniform(i * cx + door / 2 + 0.4, (i + 1) * cx - door / 2 - 0.4) if i == open_i else None
            wall((i * cx, j * cy - h), ((i + 1) * cx, j * cy + h), 0, at)
    for i in range(1, nx):
        for j in range(ny):
            wall((i * cx - h, j * cy), (i * cx + h, (j + 1) * cy), 1, rng.uniform(j * cy + door / 2 + 0.4, (j + 1) * cy - door / 2 - 0.4))
    start = (_r(rng.uniform(0.8, cx - 0.8)), _r(min(0.8, cy / 3)), START_ALTITUDE)
    targets = [(_r(rng.uniform(i * cx + 0.6, (i + 1) * cx - 0.6)), _r(rng.uniform(j * cy + 0.6, (j + 1) * cy - 0.6))) for j in range(1, ny) for i in range(nx) for _ in range(2)]
    rng.shuffle(targets)
    return Layout(boxes, start, targets, f"{nx} × {ny} rooms of {cx:.2f} × {cy:.2f} m, full-height walls with doors {door:.2f} m wide" + (", an AR tag on each face of a wall beside each door" if tags else ""))


def _toml_value(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_toml_value(e) for e in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(e)}" for k, e in v.items()) + " }"
    return repr(float(v)) if isinstance(v, float) else str(v)


def _toml(kind: str, size, seed: int, count: int, tags: bool, layout: Layout, targets, routes, command: str) -> str:
    name = f"{kind}-{seed}"
    lines = [
        f"# A generated {kind} layout: {layout.notes}.",
        f"# Made by `{command} --out FILE`; the same command writes the same file.",
        "# Every target needs a way round obstacles: the routes of the planner's sphere from the start",
        "# (geodesic, `ubnav scenario check` prints them) against the straight line:",
        *(f"#   {tuple(r['target'])}: route {r['length']:.2f} m, straight {r['straight']:.2f} m" for r in routes),
        "# Everything not set here is a default (scenarios/defaults.toml: the paper's numbers).",
        "",
        "[scenario]",
        f'name = "{name}"',
        f'description = "Generated {kind} layout {size[0]:g} × {size[1]:g} × {size[2]:g} m, seed {seed}, {count} targets"',
        "",
        "[region]",
        "min = [0.0, 0.0, 0.0]",
        f"max = {_toml_value(tuple(float(v) for v in size))}",
    ]
    for b in layout.boxes:
        lines += ["", "[[obstacles]]", f'name = "{b.name}"', f"min = {_toml_value(b.min)}", f"max = {_toml_value(b.max)}"]
        if b.tags:
            lines.append(f"tags = {_toml_value(b.tags)}")
    lines += ["", "[uav]", f"start = {_toml_value(layout.start)}", "", "[target]", "locations = ["]
    lines += [f"  {_toml_value((t[0], t[1], TARGET_HEIGHT))}," for t in targets]
    lines += ["]", ""]
    return "\n".join(lines)


def _draw(kind: str, rng: random.Random, size, tags: bool) -> Layout:
    builders: dict[str, Callable[[], Layout]] = {
        "shelves": lambda: _shelves(rng, size),
        "maze": lambda: _maze(rng, size),
        "forest": lambda: _forest(rng, size),
        "rooms": lambda: _rooms(rng, size, tags),
    }
    return builders[kind]()


def _straight_blocked(layout: Layout, place: tuple[float, float]) -> bool:
    """Whether the level straight flight from the start to above ``place`` passes within the
    collision radius of an obstacle (slab test of the segment against the grown boxes)."""
    (x0, y0, z0), (x1, y1) = layout.start, place
    for b in layout.boxes:
        if b.max[2] + RADIUS <= z0:
            continue
        t0, t1 = 0.0, 1.0
        for p0, d, lo, hi in ((x0, x1 - x0, b.min[0] - RADIUS, b.max[0] + RADIUS), (y0, y1 - y0, b.min[1] - RADIUS, b.max[1] + RADIUS)):
            if abs(d) < 1e-12:
                if not lo <= p0 <= hi:
                    t0, t1 = 1.0, 0.0
                continue
            a, c = sorted(((lo - p0) / d, (hi - p0) / d))
            t0, t1 = max(t0, a), min(t1, c)
        if t0 <= t1:
            return True
    return False


def generate(kind: str, size: tuple[float, float, float], seed: int, targets: int = 3, tags: bool = False, command: str = "") -> str:
    """The TOML text of a generated scenario. Raises ``ValueError`` for a bad argument, or when
    no layout of this size holds ``targets`` targets that need a detour."""
    if kind not in LAYOUTS:
        raise ValueError(f"--layout must be one of {', '.join(LAYOUTS)}, not {kind!r}")
    if len(size) != 3 or not all(v > 0 for v in size):
        raise ValueError(f"--size must be three positive lengths X,Y,Z (m), not {size}")
    if size[0] < 3.0 or size[1] < 4.0 or size[2] < 1.5:
        raise ValueError(f"--size {size}: a layout needs at least 3 × 4 × 1.5 m")
    if targets < 1:
        raise ValueError(f"--targets must be at least 1, not {targets}")
    if tags and kind != "rooms":
        raise ValueError("--tags puts AR tags beside doors: only --layout rooms has doors")
    rng = random.Random(seed)
    for _ in range(MAX_TRIES):
        layout = _draw(kind, rng, size, tags)
        chosen = _chosen_targets(kind, size, seed, tags, layout, targets)
        if chosen is not None:
            places, routes = chosen
            return _toml(kind, size, seed, targets, tags, layout, places, routes, command)
    raise ValueError(f"no {kind} layout of {size[0]:g} × {size[1]:g} × {size[2]:g} m with {targets} targets that need a way round was found in {MAX_TRIES} tries from seed {seed}: try a larger --size or fewer --targets")


def _chosen_targets(kind, size, seed, tags, layout: Layout, count: int):
    """The first ``count`` candidate places (in the layout's order) that are valid target
    locations needing a detour, and their routes; None when there are fewer."""
    chosen, routes = [], []
    for place in layout.targets:
        if not _straight_blocked(layout, place) or any((place[0] - p[0]) ** 2 + (place[1] - p[1]) ** 2 <= 1.0 for p in chosen):
            continue
        text = _toml(kind, size, seed, 1, tags, layout, [place], [], "")
        try:
            scenario = Scenario.from_toml(text, "generated")
            route = scenario_routes(scenario)[0]
        except ScenarioError:
            continue
        if route["length"] >= route["straight"] + DETOUR_M[kind]:
            chosen.append(place)
            routes.append(route)
            if len(chosen) == count:
                return chosen, routes
    return None
