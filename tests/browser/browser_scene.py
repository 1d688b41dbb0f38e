"""Reading the 3D viewer's scene from the page itself.

viser's client exposes its scene for end-to-end tests: ``window.__viserMutable.nodeRefFromName``
maps scene-node names to the three.js objects it renders, and ``window.__viserSceneTree``
holds each node's props as applied in the browser. ``SCENE_JS`` measures, in the page, what
was drawn: the extents of each node's meshes in its parent's frame (the true dimensions), the
body's position, the beams' hinge angles and each contact arrow's visibility and length.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass
from typing import Any

from playwright.sync_api import Locator, Page, expect
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError

SCENE_JS = """
() => {
  const m = window.__viserMutable;
  const tree = window.__viserSceneTree;
  if (!m || !tree || !m.nodeRefFromName['/robot/body']) return null;
  const refs = m.nodeRefFromName;
  const state = tree.getState();
  function extent(name) {
    const node = refs[name];
    if (!node || !node.parent) return null;
    node.updateWorldMatrix(true, true);
    const inv = node.parent.matrixWorld.clone().invert();
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    node.traverse((o) => {
      if (!o.isMesh || o.isInstancedMesh || !o.geometry) return;
      o.geometry.computeBoundingBox();
      const bb = o.geometry.boundingBox;
      const mtx = o.matrixWorld.clone().premultiply(inv);
      for (const x of [bb.min.x, bb.max.x]) for (const y of [bb.min.y, bb.max.y]) for (const z of [bb.min.z, bb.max.z]) {
        const v = bb.min.clone().set(x, y, z).applyMatrix4(mtx).toArray();
        for (let i = 0; i < 3; i++) { lo[i] = Math.min(lo[i], v[i]); hi[i] = Math.max(hi[i], v[i]); }
      }
    });
    return hi[0] === -Infinity ? null : hi.map((h, i) => h - lo[i]);
  }
  function arrow(name) {
    const node = refs[name], s = state[name];
    if (!node || !s) return null;
    const p = s.message.props.points;
    const len = p.length >= 6 ? Math.hypot(p[3] - p[0], p[4] - p[1], p[5] - p[2]) : 0;
    return { visible: !!(node.visible && s.effectiveVisibility), length: len };
  }
  const body = refs['/robot/body'];
  return {
    names: Object.keys(refs),
    body: body.position.toArray(),
    bodyQuat: body.quaternion.toArray(),
    hinges: ['/robot/beam1', '/robot/beam2'].map((n) => refs[n] ? refs[n].quaternion.toArray() : null),
    shell: extent('/robot/body/shell'),
    plates: [extent('/robot/beam1/plate'), extent('/robot/beam2/plate')],
    arrows: [arrow('/robot/force1'), arrow('/robot/force2')],
  };
}
"""


@dataclass(frozen=True)
class Scene:
    names: list[str]
    body: tuple[float, float, float]
    beam_angles_rad: tuple[float, float]  # rotation of each hinge about +Y
    shell_extent: tuple[float, float, float] | None
    plate_extents: list[tuple[float, float, float] | None]
    arrows: list[dict[str, Any] | None]

    @property
    def visible_arrows(self) -> int:
        return sum(1 for a in self.arrows if a and a["visible"] and a["length"] > 1e-4)


def _about_y(q: list[float] | None) -> float:
    if q is None:
        return math.nan
    x, y, z, w = q
    return 2.0 * math.atan2(y, w)


def read_scene(page: Page) -> Scene | None:
    raw = page.evaluate(SCENE_JS)
    if raw is None:
        return None
    return Scene(
        names=raw["names"],
        body=tuple(raw["body"]),
        beam_angles_rad=tuple(_about_y(q) for q in raw["hinges"]),
        shell_extent=None if raw["shell"] is None else tuple(raw["shell"]),
        plate_extents=[None if p is None else tuple(p) for p in raw["plates"]],
        arrows=raw["arrows"],
    )


def wait_scene(page: Page, timeout_s: float = 60.0) -> Scene:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        scene = read_scene(page)
        if scene is not None and scene.shell_extent is not None:
            return scene
        time.sleep(0.25)
    raise AssertionError("the viewer's scene did not appear in the page")


def dismiss_notifications(page: Page) -> None:
    """Close viser's toasts (e.g. the software-rendering warning) before a screenshot."""
    for button in page.locator(".mantine-Notification-root button").all():
        with contextlib.suppress(Exception):  # a toast that closed by itself
            button.click(timeout=1000)
    time.sleep(0.3)


def number_input(page: Page, label: str) -> Locator:
    """The number box of the panel's slider called ``label``."""
    boxes = page.locator("input.mantine-NumberInput-input")
    row = page.locator("div").filter(has=page.get_by_text(label, exact=True)).filter(has=boxes)
    return row.last.locator("input.mantine-NumberInput-input")


def seek(page: Page, t_s: float) -> None:
    """Type a time into the panel, as a user would."""
    box = number_input(page, "Time (s)")
    box.fill(f"{t_s:.2f}")
    box.press("Enter")


def pause(page: Page, timeout_s: float = 60.0) -> None:
    """Press Pause until the panel offers Play. Playback may stop at the end on its own, even
    while we reach for the button, and a busy software-rendered page can take seconds to
    answer a click, so each press is given a few seconds and then the button is read again."""
    play = page.get_by_role("button", name="Play")
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if play.count():
            break
        button = page.get_by_role("button", name="Pause")
        if button.count():
            with contextlib.suppress(PlaywrightTimeoutError):
                button.click(timeout=5000)
        with contextlib.suppress(AssertionError):
            expect(play).to_be_visible(timeout=5000)
    expect(play).to_be_visible(timeout=5000)


NODES_JS = """
(names) => {
  const m = window.__viserMutable;
  const tree = window.__viserSceneTree;
  if (!m || !tree) return null;
  const state = tree.getState();
  const out = {};
  for (const name of names) {
    const node = m.nodeRefFromName[name], s = state[name];
    if (!s) { out[name] = null; continue; }
    const props = s.message.props || {};
    let hash = null;
    if (props._data) {  // an image's encoded bytes: FNV-1a, to tell one texture from another
      hash = 2166136261;
      for (const b of props._data) hash = Math.imul(hash ^ b, 16777619) >>> 0;
    }
    out[name] = {  // a label is drawn as HTML, with no three.js object of its own
      position: node ? node.position.toArray() : null,
      visible: !!((node ? node.visible : s.visibility) && s.effectiveVisibility),
      text: props.text === undefined ? null : props.text,
      image_hash: hash,
      color: props.color === undefined ? null : Array.from(props.color),
    };
  }
  return out;
}
"""


@dataclass(frozen=True)
class Node:
    """One scene node as the page has it: its position in its parent's frame, whether it
    shows, a label's text, an image's content hash and a mesh's colour."""

    position: tuple[float, float, float] | None
    visible: bool
    text: str | None
    image_hash: int | None
    color: tuple[int, ...] | None = None


def read_nodes(page: Page, *names: str) -> dict[str, Node | None]:
    """The named scene nodes as the page has them (None for a node it does not have)."""
    raw = page.evaluate(NODES_JS, list(names)) or {}
    return {
        name: None
        if raw.get(name) is None
        else Node(
            position=None if raw[name]["position"] is None else tuple(raw[name]["position"]),
            visible=raw[name]["visible"],
            text=raw[name]["text"],
            image_hash=raw[name]["image_hash"],
            color=None if raw[name]["color"] is None else tuple(raw[name]["color"]),
        )
        for name in names
    }


ARROWS_JS = """
(names) => {
  const m = window.__viserMutable;
  const tree = window.__viserSceneTree;
  if (!m || !tree) return null;
  const state = tree.getState();
  const out = {};
  for (const name of names) {
    const node = m.nodeRefFromName[name], s = state[name];
    if (!node || !s) { out[name] = null; continue; }
    const p = Array.from(s.message.props.points);
    out[name] = {
      visible: !!(node.visible && s.effectiveVisibility),
      start: p.length >= 6 ? p.slice(0, 3) : null,
      length: p.length >= 6 ? Math.hypot(p[3] - p[0], p[4] - p[1], p[5] - p[2]) : 0,
    };
  }
  return out;
}
"""


@dataclass(frozen=True)
class Arrow:
    """A force arrow as the page draws it: shown or not, where it starts, how long it is (m)."""

    visible: bool
    start: tuple[float, float, float] | None
    length: float


def read_arrows(page: Page, *names: str) -> dict[str, Arrow | None]:
    """The named arrows (``/robot/forceI``) as the page has them (None: not in its scene)."""
    raw = page.evaluate(ARROWS_JS, list(names)) or {}
    return {
        name: None
        if raw.get(name) is None
        else Arrow(
            visible=raw[name]["visible"],
            start=None if raw[name]["start"] is None else tuple(raw[name]["start"]),
            length=raw[name]["length"],
        )
        for name in names
    }


CAMERA_JS = """
() => {
  const m = window.__viserMutable;
  if (!m || !m.camera || !m.nodeRefFromName['']) return null;
  // three.js is +Y up; viser's world (+Z up) is the scene root's frame.
  const root = m.nodeRefFromName[''];
  root.updateWorldMatrix(true, false);
  return root.worldToLocal(m.camera.position.clone()).toArray();
}
"""


def camera_position(page: Page) -> tuple[float, float, float] | None:
    """The page's camera position in viser's world frame (+Z up, metres)."""
    raw = page.evaluate(CAMERA_JS)
    return None if raw is None else (raw[0], raw[1], raw[2])
