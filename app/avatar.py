"""The 3D avatar: viser's own server (own port), embedded in the dashboard by an iframe.

The scene is built once — a floor grid, the user's bones and joints, the template ghost —
as batched meshes (a unit cylinder and a unit sphere, one instance per bone or joint); each
frame then only moves instances (positions, orientations, scales, colours), one atomic
update per frame. The web process's pump hands frames in with :meth:`Avatar.offer`, which
only keeps the newest; the avatar's own thread draws at most ``hz`` times a second, so
neither the worker nor the pump ever waits for viser.

Display space: Kinect camera space mirrored left-right (the screen acts as a mirror: lift
your left arm and the avatar lifts the arm on your left), the floor at y = 0, the user at
the origin; the ghost stands beside them. Joints and bones are coloured by how far the
user's joint is from the ghost's (green within 5 cm, amber at 10, red beyond 15).
"""

from __future__ import annotations

import threading
import time

import numpy as np

from pipeline.skeleton import BONES

GHOST_OFFSET_M = 0.9  # beside the user: +x, on the screen's left as the camera looks along +z
FOOT_DROP_M = 0.07  # ankle joint above the floor
FLOOR_SMOOTHING, SPOT_SMOOTHING = 0.05, 0.05
BONE_RADIUS, JOINT_RADIUS = 0.028, 0.045
GOOD, FAIR, BAD = np.array([52, 211, 153]), np.array([251, 191, 36]), np.array([248, 113, 113])
NEUTRAL, GHOST = np.array([125, 211, 252]), np.array([148, 163, 184])
MIRROR = np.array([-1.0, 1.0, 1.0])
STALE_S = 2.0  # no frame for this long (a source that sends none): the skeletons go


def _sphere(subdivisions: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """A unit icosphere (vertices, faces)."""
    t = (1 + 5**0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t)]
    v += [(0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4)]
    f += [(11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8)]
    f += [(3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    faces = f
    for _ in range(subdivisions):
        cache: dict[tuple[int, int], int] = {}

        def middle(a: int, b: int, cache: dict[tuple[int, int], int] = cache) -> int:
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return np.array(verts, np.float32), np.array(faces, np.uint32)


def _cylinder(segments: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A unit cylinder along +Z from z = 0 to 1, radius 1, capped."""
    a = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a)], axis=1)
    verts = np.concatenate(
        [np.c_[ring, np.zeros(segments)], np.c_[ring, np.ones(segments)], [[0, 0, 0], [0, 0, 1]]]
    )
    faces = []
    for i in range(segments):
        j = (i + 1) % segments
        faces += [(i, j, segments + i), (j, segments + j, segments + i)]
        faces += [(2 * segments, j, i), (2 * segments + 1, segments + i, segments + j)]
    return verts.astype(np.float32), np.array(faces, np.uint32)


def _z_to(directions: np.ndarray) -> np.ndarray:
    """(N, 3) unit vectors → (N, 4) wxyz quaternions turning +Z onto each."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, directions)
    w = 1.0 + directions @ z
    q = np.c_[w, axis]
    flipped = w < 1e-6  # pointing down −Z: half a turn about X
    q[flipped] = [0.0, 1.0, 0.0, 0.0]
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def deviation_colours(deviation: np.ndarray | None, n: int) -> np.ndarray:
    """(n, 3) uint8: green → amber → red by metres of deviation; neutral blue if unknown."""
    if deviation is None:
        return np.tile(NEUTRAL, (n, 1)).astype(np.uint8)
    d = np.nan_to_num(np.asarray(deviation, float), nan=0.0)
    lo = np.clip((d - 0.05) / 0.05, 0, 1)[:, None]
    hi = np.clip((d - 0.10) / 0.05, 0, 1)[:, None]
    return ((GOOD * (1 - lo) + FAIR * lo) * (1 - hi) + BAD * hi).astype(np.uint8)


class Skeleton3D:
    """One skeleton's batched bones and joints in the scene."""

    def __init__(self, scene, name: str, colour: np.ndarray, opacity: float | None) -> None:
        self.parents = [(c, p) for p, c in BONES]
        n_bones, n_joints = len(self.parents), len(BONES) + 1
        sphere, cylinder = _sphere(), _cylinder()
        self.bones = scene.add_batched_meshes_simple(
            f"{name}/bones",
            *cylinder,
            batched_wxyzs=np.tile([1.0, 0, 0, 0], (n_bones, 1)),
            batched_positions=np.zeros((n_bones, 3)),
            batched_scales=np.zeros((n_bones, 3)),
            batched_colors=np.tile(colour, (n_bones, 1)),
            opacity=opacity,
            lod="off",
        )
        self.joints = scene.add_batched_meshes_simple(
            f"{name}/joints",
            *sphere,
            batched_wxyzs=np.tile([1.0, 0, 0, 0], (n_joints, 1)),
            batched_positions=np.zeros((n_joints, 3)),
            batched_scales=np.zeros(n_joints),
            batched_colors=np.tile(colour, (n_joints, 1)),
            opacity=opacity,
            lod="off",
        )

    def update(self, points: np.ndarray, colours: np.ndarray | None = None) -> None:
        """Move the instances to ``points`` (15, 3) display space; NaN joints vanish."""
        seen = np.isfinite(points).all(axis=1)
        safe = np.where(seen[:, None], points, 0.0)
        child = np.array([c for c, _ in self.parents])
        parent = np.array([p for _, p in self.parents])
        vec = safe[child] - safe[parent]
        length = np.linalg.norm(vec, axis=1)
        ok = seen[child] & seen[parent] & (length > 1e-6)
        direction = np.where(ok[:, None], vec / np.maximum(length, 1e-6)[:, None], [0, 0, 1.0])
        self.bones.batched_positions = safe[parent].astype(np.float32)
        self.bones.batched_wxyzs = _z_to(direction).astype(np.float32)
        self.bones.batched_scales = np.c_[
            np.full(len(ok), BONE_RADIUS) * ok, np.full(len(ok), BONE_RADIUS) * ok, length * ok
        ].astype(np.float32)
        self.joints.batched_positions = safe.astype(np.float32)
        self.joints.batched_scales = (JOINT_RADIUS * seen).astype(np.float32)
        if colours is not None:
            self.joints.batched_colors = colours
            self.bones.batched_colors = colours[child]


class Avatar:
    """viser server + scene + a drawing thread fed with :meth:`offer`."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8081, hz: float = 30.0) -> None:
        import viser

        self.server = viser.ViserServer(host=host, port=port, label="Kinefit", verbose=False)
        self.port = self.server.get_port()  # the port it really bound (next free one)
        self.hz = hz
        self._latest: dict | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._floor: float | None = None
        self._spot: np.ndarray | None = None
        self._build()
        self._thread = threading.Thread(target=self._draw_loop, name="kinefit-avatar", daemon=True)
        self._thread.start()

    def _build(self) -> None:
        server = self.server
        server.gui.configure_theme(
            dark_mode=True,
            show_logo=False,
            show_share_button=False,
            brand_color=(52, 211, 153),
        )
        server.gui.main_panel.minimize()  # the avatar, not viser's controls, fills the frame
        server.scene.set_up_direction("+y")
        server.scene.add_grid(
            "/floor",
            width=6.0,
            height=6.0,
            plane="xz",
            cell_size=0.25,
            section_size=1.0,
            cell_color=(51, 65, 85),
            section_color=(71, 85, 105),
            position=(GHOST_OFFSET_M / 2, 0.0, 0.0),
        )
        server.initial_camera.position = (GHOST_OFFSET_M / 2, 1.25, -2.5)
        server.initial_camera.look_at = (GHOST_OFFSET_M / 2, 0.9, 0.0)
        server.initial_camera.up = (0.0, 1.0, 0.0)
        self.user = Skeleton3D(server.scene, "/user", NEUTRAL, None)
        self.ghost = Skeleton3D(server.scene, "/ghost", GHOST, 0.45)

    def offer(self, frame: dict) -> None:
        """Hand in a frame (never blocks; only the newest is drawn)."""
        with self._lock:
            self._latest = frame
        self._wake.set()

    def close(self) -> None:
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=2)
        self.server.stop()

    def _draw_loop(self) -> None:
        period = 1.0 / self.hz
        drawn: float | None = None  # when the shown frame came; None: nothing shown
        while not self._stop.is_set():
            self._wake.wait(timeout=STALE_S / 4)
            self._wake.clear()
            with self._lock:
                frame, self._latest = self._latest, None
            if frame is None:
                if drawn is not None and time.monotonic() - drawn > STALE_S:
                    self.clear()  # the last pose of a source gone quiet is no one's now
                    drawn = None
                continue
            try:
                self.draw(frame)
            except Exception:  # a bad frame must not end the drawing thread
                continue
            drawn = time.monotonic()
            self._stop.wait(period)

    def clear(self) -> None:
        """Nobody shown: a webcam that is not there, a worker restarting."""
        nobody = np.full((15, 3), np.nan)
        with self.server.atomic():
            self.user.update(nobody)
            self.ghost.update(nobody)
        self.server.flush()

    def _place(self, points: np.ndarray) -> np.ndarray:
        """Camera space → display space (mirrored, floor at 0, user near the origin)."""
        feet = points[[11, 14], 1]
        if np.isfinite(feet).any():
            floor = float(np.nanmin(feet)) - FOOT_DROP_M
            f = self._floor
            self._floor = floor if f is None else f + FLOOR_SMOOTHING * (floor - f)
        root = points[0]
        if np.isfinite(root).all():
            s = self._spot
            self._spot = root.copy() if s is None else s + SPOT_SMOOTHING * (root - s)
        spot = self._spot if self._spot is not None else np.zeros(3)
        origin = np.array([spot[0], self._floor or 0.0, spot[2]])
        return (points - origin) * MIRROR

    def draw(self, frame: dict) -> None:
        points = np.asarray(frame["positions"], dtype=np.float64)
        ghost = frame.get("ghost")
        with self.server.atomic():
            self.user.update(self._place(points), deviation_colours(frame.get("deviation"), 15))
            if ghost is not None:
                shown = self._place_ghost(np.asarray(ghost, dtype=np.float64))
                self.ghost.update(shown)
            else:
                self.ghost.update(np.full((15, 3), np.nan))
        self.server.flush()

    def _place_ghost(self, ghost: np.ndarray) -> np.ndarray:
        spot = self._spot if self._spot is not None else np.zeros(3)
        origin = np.array([spot[0], self._floor or 0.0, spot[2]])
        return (ghost - origin) * MIRROR + [GHOST_OFFSET_M, 0.0, 0.0]
