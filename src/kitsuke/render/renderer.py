"""Draw mesh layers with one camera: colour, depth in metres, per-layer masks.

One shader program for every layer, GPU buffers kept per layer name and
rewritten in place each frame (``VBO.write``): cloth vertices move every
frame, the program and the buffers do not change. Shading reads as cloth:
two-sided wrap Lambert from a key light, a hemisphere ambient (sky above,
ground below) and a grazing rim; colours are sRGB, lit in linear with gamma
2 (square and sqrt: pow costs about a third of the frame on llvmpipe).

The framebuffer holds colour (RGBA8, alpha 0 where nothing was drawn), a layer
id per pixel (R32F, 0 = background, k + 1 = the k-th layer drawn) and depth.
The projection is flipped vertically so that OpenGL's rows come out in image
order (row 0 = top) with no copy on read-back; the live mirror's window
shows that image as a texture (``render/window.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import moderngl
import numpy as np

from kitsuke.render.camera import Camera
from kitsuke.render.mesh import Material, MeshLayer, face_incidence, vertex_normals
from kitsuke.render.patterns import Colour, parse_colour

__all__ = ["Lights", "Material", "MeshLayer", "RenderedFrame", "Renderer"]

_VERTEX_SHADER = """
#version 330
uniform mat4 u_view_proj;
in vec3 in_pos;
in vec3 in_normal;
in vec2 in_uv;
out vec3 v_pos;
out vec3 v_normal;
out vec2 v_uv;
void main() {
    v_pos = in_pos;
    v_normal = in_normal;
    v_uv = in_uv;
    gl_Position = u_view_proj * vec4(in_pos, 1.0);
}
"""

_FRAGMENT_SHADER = """
#version 330
uniform vec3 u_eye;
uniform vec3 u_key_dir;
uniform vec3 u_key_colour;
uniform vec3 u_sky;
uniform vec3 u_ground;
uniform vec3 u_colour;
uniform vec3 u_tint;
uniform float u_wrap;
uniform float u_ambient;
uniform float u_rim;
uniform vec2 u_uv_scale;
uniform bool u_textured;
uniform sampler2D u_texture;
uniform float u_layer_id;
in vec3 v_pos;
in vec3 v_normal;
in vec2 v_uv;
layout(location = 0) out vec4 f_colour;
layout(location = 1) out float f_layer;
void main() {
    vec3 n = normalize(v_normal);
    vec3 v = normalize(u_eye - v_pos);
    float nv = dot(n, v);
    if (nv < 0.0) { n = -n; nv = -nv; }          // two-sided: the side seen
    vec3 albedo = u_colour;
    if (u_textured) {
        vec3 t = texture(u_texture, v_uv * u_uv_scale).rgb;
        albedo = t * t;                                // sRGB to linear, gamma 2
    }
    albedo *= u_tint;
    float diffuse = max((dot(n, u_key_dir) + u_wrap) / (1.0 + u_wrap), 0.0);
    vec3 hemi = mix(u_ground, u_sky, 0.5 + 0.5 * n.y);
    vec3 lit = albedo * (u_key_colour * diffuse + u_ambient * hemi);
    float grazing = 1.0 - nv;
    lit += u_rim * grazing * grazing * grazing * u_sky;
    f_colour = vec4(sqrt(clamp(lit, 0.0, 1.0)), 1.0);  // linear to sRGB, gamma 2
    f_layer = u_layer_id;
}
"""

# Flip y in clip space: rows come out top first (see the module docstring).
_FLIP_Y = np.diag([1.0, -1.0, 1.0, 1.0])


def _linear(colour: Colour) -> tuple[float, float, float]:
    """sRGB colour -> linear RGB floats (gamma 2, as the shader)."""
    c = (parse_colour(colour) / 255.0) ** 2
    return float(c[0]), float(c[1]), float(c[2])


@dataclass(frozen=True)
class Lights:
    """The scene's light: a key light and a hemisphere.

    Attributes
    ----------
    key_direction
        (3,) world direction *towards* the key light (normalised on use).
    key_colour, sky_colour, ground_colour
        sRGB colours.
    """

    key_direction: tuple[float, float, float] = (0.35, 0.8, 0.6)
    key_colour: Colour = "#f2ede4"
    sky_colour: Colour = "#c9d6e8"
    ground_colour: Colour = "#6b6157"


@dataclass
class RenderedFrame:
    """One frame's read-back.

    Attributes
    ----------
    colour
        (H, W, 4) uint8 RGBA, alpha 0 where nothing was drawn; row 0 = top.
    depth_m
        (H, W) float32 distance along the optical axis, metres; inf where empty.
    masks
        Layer name -> (H, W) bool, pixels where that layer is the visible one.
    """

    colour: np.ndarray
    depth_m: np.ndarray
    masks: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(eq=False)
class _LayerBuffers:
    """GPU state of one layer, kept across frames."""

    n_vertices: int
    n_faces: int
    positions: moderngl.Buffer
    normals: moderngl.Buffer
    uv: moderngl.Buffer
    indices: moderngl.Buffer
    vao: moderngl.VertexArray
    faces: np.ndarray
    incidence: object = None  # scipy.sparse (V, F), for the normals
    uv_fixed: bool = False
    texture: moderngl.Texture | None = None
    pattern: np.ndarray | None = None

    def release(self) -> None:
        for obj in (self.vao, self.positions, self.normals, self.uv, self.indices, self.texture):
            if obj is not None:
                obj.release()


class Renderer:
    """Draws mesh layers into an offscreen framebuffer and reads it back.

    Parameters
    ----------
    ctx
        An OpenGL context (:mod:`kitsuke.render.context`).
    width_px, height_px
        Image size; a camera drawn with must have the same.
    lights
        The light; see :class:`Lights`.
    """

    def __init__(
        self, ctx: moderngl.Context, width_px: int, height_px: int, lights: Lights | None = None
    ) -> None:
        self.ctx = ctx
        self.width_px = int(width_px)
        self.height_px = int(height_px)
        self.lights = lights or Lights()
        self.program = ctx.program(vertex_shader=_VERTEX_SHADER, fragment_shader=_FRAGMENT_SHADER)
        size = (self.width_px, self.height_px)
        self._colour_rb = ctx.renderbuffer(size, 4)
        self._layer_rb = ctx.renderbuffer(size, 1, dtype="f4")
        self._depth_rb = ctx.depth_renderbuffer(size)
        self.framebuffer = ctx.framebuffer([self._colour_rb, self._layer_rb], self._depth_rb)
        self._buffers: dict[str, _LayerBuffers] = {}
        self._names: list[str] = []
        self._camera: Camera | None = None
        self._set_lights()

    # -- drawing -----------------------------------------------------------------------------

    def draw(self, layers: Sequence[MeshLayer], camera: Camera) -> None:
        """Draw ``layers`` (depth-tested against each other) seen by ``camera``.

        Raises
        ------
        ValueError
            Camera size differs from the renderer's, duplicate layer names,
            or malformed arrays.
        """
        if (camera.width_px, camera.height_px) != (self.width_px, self.height_px):
            raise ValueError(
                f"camera is {camera.width_px}x{camera.height_px}, "
                f"renderer {self.width_px}x{self.height_px}"
            )
        names = [layer.name for layer in layers]
        if len(set(names)) != len(names):
            raise ValueError(f"layer names must be unique, got {names}")
        view_proj = _FLIP_Y @ camera.projection_matrix() @ camera.view_matrix()
        self._uniform("u_view_proj").write(view_proj.T.astype("f4").tobytes())
        self._uniform("u_eye").value = tuple(float(c) for c in camera.centre_m)
        fbo = self.framebuffer
        fbo.use()
        fbo.viewport = (0, 0, self.width_px, self.height_px)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE)
        for k, layer in enumerate(layers):
            buffers = self._upload(layer)
            self._set_material(layer.material, buffers)
            self._uniform("u_layer_id").value = float(k + 1)
            buffers.vao.render(moderngl.TRIANGLES)
        self._names = names
        self._camera = camera

    def read_colour(self, box: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """(H, W, 4) uint8 RGBA of the last draw, row 0 = top; alpha 0 where empty.

        ``box`` (row0, row1, col0, col1), half-open: read only those pixels
        (a (row1 - row0, col1 - col0, 4) array).
        """
        r0, r1, c0, c1 = (0, self.height_px, 0, self.width_px) if box is None else box
        out = np.empty((r1 - r0, c1 - c0, 4), np.uint8)
        self.framebuffer.read_into(out, viewport=(c0, r0, c1 - c0, r1 - r0), components=4, attachment=0)
        return out

    def read_depth_m(self, box: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """(H, W) float32 depth of the last draw along the optical axis, metres; inf where empty.

        ``box`` (row0, row1, col0, col1), half-open: read only those pixels
        (a (row1 - row0, col1 - col0) array).
        """
        if box is None:
            box = (0, self.height_px, 0, self.width_px)
        r0, r1, c0, c1 = box
        raw = np.empty((r1 - r0, c1 - c0), np.float32)
        # Rows come back top first (the projection flips Y), so image rows are framebuffer rows.
        self.framebuffer.read_into(raw, viewport=(c0, r0, c1 - c0, r1 - r0), components=1, attachment=-1,
                                   dtype="f4")
        return self._require_camera().linearise_depth(raw)

    def read_layer_ids(self) -> np.ndarray:
        """(H, W) int32: 0 where empty, k + 1 where the k-th layer of the last draw is seen."""
        raw = np.empty((self.height_px, self.width_px), np.float32)
        self.framebuffer.read_into(raw, components=1, attachment=1, dtype="f4")
        return np.rint(raw).astype(np.int32)

    def read_masks(self) -> dict[str, np.ndarray]:
        """Layer name -> (H, W) bool visible pixels, for the last draw."""
        ids = self.read_layer_ids()
        return {name: ids == k + 1 for k, name in enumerate(self._names)}

    # -- one call each -----------------------------------------------------------------------

    def render(self, layers: Sequence[MeshLayer], camera: Camera) -> np.ndarray:
        """Draw and read back colour: (H, W, 4) uint8 RGBA, row 0 = top."""
        self.draw(layers, camera)
        return self.read_colour()

    def render_depth_m(self, layers: Sequence[MeshLayer], camera: Camera) -> np.ndarray:
        """Draw and read back depth: (H, W) float32 metres along the optical axis, inf empty."""
        self.draw(layers, camera)
        return self.read_depth_m()

    def render_masks(
        self, layers: Sequence[MeshLayer], camera: Camera
    ) -> dict[str, np.ndarray]:
        """Draw and return layer name -> (H, W) bool pixels where that layer is visible."""
        self.draw(layers, camera)
        return self.read_masks()

    def render_layer_alone(self, layer: MeshLayer, camera: Camera) -> np.ndarray:
        """(H, W) bool pixels ``layer`` covers when drawn alone (occluders ignored)."""
        return self.render_masks([layer], camera)[layer.name]

    def render_frame(self, layers: Sequence[MeshLayer], camera: Camera) -> RenderedFrame:
        """Draw once, read back colour, depth and masks."""
        self.draw(layers, camera)
        return RenderedFrame(self.read_colour(), self.read_depth_m(), self.read_masks())

    def forget(self, name: str) -> None:
        """Free the GPU buffers kept for layer ``name`` (a layer no longer drawn)."""
        buffers = self._buffers.pop(name, None)
        if buffers is not None:
            buffers.release()

    def release(self) -> None:
        """Free every GPU object of this renderer (not the context)."""
        for name in list(self._buffers):
            self.forget(name)
        for obj in (self.framebuffer, self._colour_rb, self._layer_rb, self._depth_rb,
                    self.program):
            obj.release()

    # -- internals ---------------------------------------------------------------------------

    def _require_camera(self) -> Camera:
        if self._camera is None:
            raise RuntimeError("nothing drawn yet")
        return self._camera

    def _uniform(self, name: str) -> moderngl.Uniform:
        """The shader program's uniform ``name`` (moderngl types a member as any of four kinds)."""
        member = self.program[name]
        if not isinstance(member, moderngl.Uniform):
            raise TypeError(f"shader member {name!r} is a {type(member).__name__}, not a uniform")
        return member

    def _set_lights(self) -> None:
        lights = self.lights
        d = np.asarray(lights.key_direction, dtype=float)
        self._uniform("u_key_dir").value = tuple(float(c) for c in d / np.linalg.norm(d))
        self._uniform("u_key_colour").value = _linear(lights.key_colour)
        self._uniform("u_sky").value = _linear(lights.sky_colour)
        self._uniform("u_ground").value = _linear(lights.ground_colour)

    def _set_material(self, m: Material, buffers: _LayerBuffers) -> None:
        self._uniform("u_colour").value = _linear(m.colour)
        self._uniform("u_tint").value = _linear(m.tint)
        self._uniform("u_wrap").value = float(m.wrap)
        self._uniform("u_ambient").value = float(m.ambient)
        self._uniform("u_rim").value = float(m.rim)
        texture, pattern = buffers.texture, buffers.pattern
        textured = texture is not None and pattern is not None
        self._uniform("u_textured").value = textured
        if texture is not None and pattern is not None:
            h, w = pattern.shape[:2]
            su, sv = np.broadcast_to(np.asarray(m.uv_scale, dtype=float), (2,))
            self._uniform("u_uv_scale").value = (float(su), float(sv * w / h))
            texture.use(location=0)
            self._uniform("u_texture").value = 0

    def _upload(self, layer: MeshLayer) -> _LayerBuffers:
        """Write the layer's arrays into its GPU buffers, creating them on first use."""
        verts = np.ascontiguousarray(layer.vertices_m, dtype=np.float32)
        faces = layer.faces
        if verts.ndim != 2 or verts.shape[1] != 3:
            raise ValueError(f"layer {layer.name!r}: vertices_m must be (V, 3), got {verts.shape}")
        if faces.ndim != 2 or faces.shape[1] != 3:
            raise ValueError(f"layer {layer.name!r}: faces must be (F, 3), got {faces.shape}")
        buffers = self._buffers.get(layer.name)
        if buffers is not None and (
            buffers.n_vertices != len(verts) or buffers.n_faces != len(faces)
        ):
            self.forget(layer.name)
            buffers = None
        if buffers is None:
            buffers = self._create(layer.name, len(verts), faces)
        elif faces is not buffers.faces and not np.array_equal(faces, buffers.faces):
            self._check_faces(layer.name, faces, len(verts))
            buffers.indices.write(np.ascontiguousarray(faces, dtype=np.int32))
            buffers.faces = faces
            buffers.incidence = None
        buffers.positions.write(verts)
        normals = layer.normals
        if normals is None:
            if buffers.incidence is None:
                buffers.incidence = face_incidence(faces, len(verts))
            normals = vertex_normals(verts, faces, buffers.incidence)
        buffers.normals.write(np.ascontiguousarray(normals, dtype=np.float32))
        if layer.uv is not None:
            buffers.uv.write(np.ascontiguousarray(layer.uv, dtype=np.float32))
        elif not buffers.uv_fixed:  # planar uv from the first frame, kept
            buffers.uv.write(np.ascontiguousarray(verts[:, :2] * (1.0, -1.0), dtype=np.float32))
            buffers.uv_fixed = True
        self._upload_pattern(layer.material.pattern, buffers)
        return buffers

    def _create(self, name: str, n_vertices: int, faces: np.ndarray) -> _LayerBuffers:
        self._check_faces(name, faces, n_vertices)
        ctx = self.ctx
        positions = ctx.buffer(reserve=n_vertices * 12, dynamic=True)
        normals = ctx.buffer(reserve=n_vertices * 12, dynamic=True)
        uv = ctx.buffer(reserve=n_vertices * 8, dynamic=True)
        indices = ctx.buffer(np.ascontiguousarray(faces, dtype=np.int32))
        vao = ctx.vertex_array(
            self.program,
            [(positions, "3f", "in_pos"), (normals, "3f", "in_normal"), (uv, "2f", "in_uv")],
            index_buffer=indices,
            index_element_size=4,
        )
        buffers = _LayerBuffers(n_vertices, len(faces), positions, normals, uv, indices, vao,
                                faces)
        self._buffers[name] = buffers
        return buffers

    @staticmethod
    def _check_faces(name: str, faces: np.ndarray, n_vertices: int) -> None:
        if len(faces) and (faces.min() < 0 or faces.max() >= n_vertices):
            raise ValueError(f"layer {name!r}: face indices outside 0..{n_vertices - 1}")

    def _upload_pattern(self, pattern: np.ndarray | None, buffers: _LayerBuffers) -> None:
        if pattern is buffers.pattern:
            return
        if buffers.texture is not None:
            buffers.texture.release()
            buffers.texture = None
        buffers.pattern = pattern
        if pattern is None:
            return
        img = np.ascontiguousarray(pattern, dtype=np.uint8)
        if img.ndim != 3 or img.shape[2] != 3:
            raise ValueError(f"pattern must be (H, W, 3) uint8, got {img.shape}")
        tex = self.ctx.texture((img.shape[1], img.shape[0]), 3, img, alignment=1)
        tex.repeat_x = tex.repeat_y = True
        tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        tex.build_mipmaps()
        buffers.texture = tex
