"""One self-contained HTML file holding a Meshcat scene and its animation.

:class:`HtmlWindow` stands in for meshcat's server window: a ``meshcat.Visualizer``
built on it records the commands it is sent (last one per node and kind, as the
server's scene tree keeps them) instead of sending them. :meth:`HtmlWindow.html`
packs them, gzip-compressed and base64-encoded, into a page that inlines Meshcat's
own viewer (``meshcat/viewer/dist/main.min.js``) and needs no server: it opens
offline by double-click, with Meshcat's play, pause and time controls.

The page reads its query string (``file:///run.html?t=2.5&hide=robot``):

``t``
    Pause the animation at this time [s].
``hide``
    Comma-separated node names to hide in every run (``robot``, ``desired``,
    ``actual``, ``target``).

It sets ``window.tsctl = {ready, duration, labels}`` once the scene is loaded.
"""

from __future__ import annotations

import base64
import gzip
import html as html_escape
import json
import struct
from pathlib import Path
from typing import Any

import umsgpack
from meshcat.animation import Animation, AnimationClip, AnimationTrack, js_quaternion
from meshcat.commands import SetAnimation
from meshcat.path import Path as MeshcatPath

from .scene import DESIRED, Scene


class HtmlWindow:
    """A meshcat window that records commands for :meth:`html` (no server)."""

    def __init__(self) -> None:
        self._records: dict[tuple[str, ...], tuple[int, bytes]] = {}

    def send(self, command: Any) -> None:
        """Record a meshcat command (floats stored in single precision)."""
        data = command.lower()
        key = (data["type"], data["path"], str(data.get("property", "")))
        if data["type"] == "set_object":
            for old in [k for k in self._records if k[0] == "set_property" and k[1] == key[1]]:
                del self._records[old]
            self._records.pop(key, None)
        self._records[key] = (0, umsgpack.packb(data, force_float_precision="single"))

    def share(self, source: str, path: str, color: tuple[float, ...] | None,
              opacity: float) -> bool:
        """Copy the object at ``source`` to ``path`` in the page, optionally recoloured."""
        src, dst = (str(MeshcatPath(("meshcat",)).append(p).lower()) for p in (source, path))
        if ("set_object", src, "") not in self._records:
            return False
        payload = {"type": "clone", "from": src, "to": dst, "opacity": opacity,
                   "color": None if color is None else [float(c) for c in color[:3]]}
        self._records[("clone", dst, "")] = (1, json.dumps(payload).encode())
        return True

    def payload(self) -> bytes:
        """Return the records, each ``kind (u8) | length (u32 LE) | bytes``, gzipped."""
        chunks = [struct.pack("<BI", kind, len(data)) + data
                  for kind, data in self._records.values()]
        return gzip.compress(b"".join(chunks), compresslevel=9, mtime=0)

    def html(self, title: str = "tsctl", legend: str = "") -> str:
        """Return the self-contained page."""
        import meshcat

        js = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(
            encoding="utf-8")
        data = base64.b64encode(self.payload()).decode("ascii")
        return (_TEMPLATE.replace("@TITLE@", html_escape.escape(title))
                .replace("@LEGEND@", legend).replace("@DATA@", data)
                .replace("@MESHCAT@", js.replace("</script", "<\\/script")))


def animation_command(scene: Scene, fps: float) -> SetAnimation:
    """Build the meshcat ``set_animation`` of the scene's tracks (pose keyframes)."""
    anim = Animation(default_framerate=fps)
    frames = [float(t * fps) for t in scene.times]
    for track in scene.tracks:
        position = AnimationTrack("position", "vector3", list(frames),
                                  [[float(x) for x in m[:3, 3]] for m in track.poses])
        quaternion = AnimationTrack("quaternion", "quaternion", list(frames),
                                    [[float(x) for x in js_quaternion(m)] for m in track.poses])
        path = MeshcatPath(("meshcat",)).append(track.path)
        anim.clips[path] = AnimationClip(
            tracks={"position": position, "quaternion": quaternion}, fps=fps)
    return SetAnimation(anim, play=True, repetitions=1)


def legend_html(scene: Scene) -> str:
    """Return a small HTML overlay naming each run and its colours."""
    def swatch(rgb: tuple[float, ...]) -> str:
        r, g, b = (int(255 * c) for c in rgb[:3])
        return f'<span class="sw" style="background:rgb({r},{g},{b})"></span>'

    where = "overlaid, first solid" if scene.ghost else "left to right"
    rows = [f"<div>{swatch(c)}{html_escape.escape(label)} (actual)</div>"
            for label, c in zip(scene.labels, scene.colors, strict=True)]
    rows.append(f"<div>{swatch(DESIRED)}desired q<sub>d</sub>(&sigma;)</div>")
    return f"<div><b>tsctl</b> &middot; {where}</div>" + "".join(rows)



_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>@TITLE@</title>
<style>
body { margin: 0; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#tsctl-legend { position: absolute; left: 8px; top: 8px; padding: 6px 9px;
  font: 13px sans-serif; color: #fff; background: rgba(0,0,0,0.45); border-radius: 4px; }
#tsctl-legend .sw { display: inline-block; width: 12px; height: 12px; margin-right: 6px;
  vertical-align: -1px; }
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="tsctl-legend">@LEGEND@</div>
<pre id="tsctl-errors" style="display:none"></pre>
<script>
// Any script error or console.error marks the page: <body data-tsctl="error">, the
// messages in #tsctl-errors; a scene loaded without one is data-tsctl="ready".
(function () {
  function fail(text) {
    document.body.setAttribute("data-tsctl", "error");
    document.getElementById("tsctl-errors").textContent += text + "\\n";
  }
  window.addEventListener("error", function (e) { fail("error: " + (e.message || e)); });
  window.addEventListener("unhandledrejection", function (e) {
    fail("unhandled rejection: " + e.reason);
  });
  var original = console.error;
  console.error = function () {
    fail("console.error: " + Array.prototype.map.call(arguments, String).join(" "));
    original.apply(console, arguments);
  };
})();
</script>
<script>
@MESHCAT@
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
window.tsctl = {ready: false};
(async function () {
  var raw = Uint8Array.from(atob("@DATA@"), function (c) { return c.charCodeAt(0); });
  var stream = new Blob([raw]).stream().pipeThrough(new DecompressionStream("gzip"));
  var buf = new Uint8Array(await new Response(stream).arrayBuffer());
  var view = new DataView(buf.buffer), pos = 0, labels = [];
  function split(p) { return p.split("/").filter(function (x) { return x.length > 0; }); }
  function clone(cmd) {
    var src = viewer.scene_tree.find(split(cmd.from).concat(["<object>"])).object;
    var obj = src.clone();
    if (cmd.color !== null || cmd.opacity < 1) {
      var mats = Array.isArray(obj.material) ? obj.material : [obj.material];
      mats = mats.map(function (m) {
        var c = m.clone();
        if (cmd.color !== null) { c.color.setRGB(cmd.color[0], cmd.color[1], cmd.color[2]); }
        if (cmd.opacity < 1) {
          c.transparent = true; c.opacity = cmd.opacity; c.depthWrite = false;
        }
        return c;
      });
      obj.material = Array.isArray(obj.material) ? mats : mats[0];
    }
    viewer.set_object(split(cmd.to), obj);
  }
  while (pos < buf.length) {
    var kind = view.getUint8(pos), len = view.getUint32(pos + 1, true);
    var data = buf.slice(pos + 5, pos + 5 + len);
    pos += 5 + len;
    if (kind === 0) { viewer.handle_command_bytearray(data); }
    else { clone(JSON.parse(new TextDecoder().decode(data))); }
  }
  var root = viewer.scene_tree.find(["meshcat", "tsctl"]);
  labels = Object.keys(root.children);
  var params = new URLSearchParams(window.location.search);
  if (params.has("hide")) {
    params.get("hide").split(",").forEach(function (name) {
      labels.forEach(function (label) {
        var node = root.children[label].children[name];
        if (node !== undefined) { node.object.visible = false; }
      });
    });
  }
  if (params.has("t")) {
    var t = parseFloat(params.get("t"));
    viewer.animator.pause();
    viewer.animator.seek(t);
    viewer.animator.display_progress(t);
  }
  viewer.set_dirty();
  window.tsctl = {ready: true, duration: viewer.animator.duration, labels: labels};
  requestAnimationFrame(function () {  // after the first frame is drawn
    if (!document.body.hasAttribute("data-tsctl")) {
      document.body.setAttribute("data-tsctl", "ready");
    }
  });
})().catch(function (err) {
  document.getElementById("tsctl-legend").textContent = "tsctl: cannot load the scene: " + err;
  window.tsctl = {ready: false, error: String(err)};
  document.body.setAttribute("data-tsctl", "error");
  document.getElementById("tsctl-errors").textContent += "cannot load the scene: " + err;
});
</script>
</body>
</html>
"""
