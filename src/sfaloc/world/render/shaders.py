"""The surfaces: procedural material node graphs, one base colour builder per material.

Every material is the same chain: a base colour (``{material: builder}`` in :data:`BASES`:
noise-varied colour, bricks, wood grain; grass and foliage follow the season), then snow on
upward-facing surfaces, a diffuse (or, for glass, a glossy principled) BSDF, and a fog mix
towards a haze emission with ``1 - exp(-density * distance)``. What a condition changes (season,
snow, fog, wetness, leaf cover, the meadow's grass length) is read from ONE shader node group shared by all materials
(:class:`Shaders`), so a condition is applied by setting a few numbers (``CONDITION_INPUTS``).

Two parts of the chain belong to some materials only (our choices):

* wet ground (:data:`GROUND_MATERIALS`: lawn, meadow, gravel): the base colour is darkened to
  ``1 - WET_DARKEN * wetness`` of itself (water fills the pores: wet soil and grass reflect
  about half as much diffusely) and a sharp, uncoloured glossy reflection of roughness
  ``WET_ROUGHNESS`` is mixed in with weight ``WET_GLOSS * wetness * F``, F the Fresnel
  reflectance of water (``WET_IOR``): the water film mirrors the sky where the camera looks
  along the ground (towards the horizon), hardly at all where it looks down near the robot;
  ``WET_GLOSS`` < 1 because grass and gravel are no flat film;
* deciduous leaves (``foliage``): where an object-space noise of ``LEAF_GAP_SCALE`` per metre
  (remapped from ``LEAF_GAP_RANGE`` to 0..1) exceeds ``leaf_cover``, the surface is a Transparent
  BSDF (after the fog, so what is seen through the gap gets its own fog): at cover 1 nothing is
  transparent, at 0 everything, in between the crown has holes (budding, thinning). Rays pass a
  crown's front and back faces: ``sfaloc.world.render.engine.TRANSPARENT_BOUNCES``.

No bump mapping: it costs render time and is invisible at the paper's resolution.
"""
from __future__ import annotations

from typing import Callable

from sfaloc.world.render.lighting import FOG_COLOUR

AUTUMN_GRASS = (0.30, 0.24, 0.08)
AUTUMN_LEAVES = (0.45, 0.20, 0.04)
SNOW_COLOUR = (0.85, 0.87, 0.90)
CONDITION_INPUTS = ("season", "snow", "fog_density", "fog_strength", "wetness", "leaf_cover", "grass_length")
GROUND_MATERIALS = ("lawn", "meadow", "gravel")  # what gets wet after rain
WET_DARKEN = 0.45  # albedo x (1 - WET_DARKEN) at wetness 1
WET_GLOSS = 0.5  # weight of the water film's glossy reflection at wetness 1, times its Fresnel
WET_IOR = 1.33  # water
# The meadow's grass length (Condition.grass_length, 0 just cut .. 1 long): the weight of the fine
# blade noise in its colour grows from 0.6 (the lawn's) by MEADOW_LENGTH_CONTRAST, and the colour is
# darkened by MEADOW_LENGTH_DARKEN (the shade between long blades); at 0 the meadow is as before.
MEADOW_LENGTH_CONTRAST = 1.2
MEADOW_LENGTH_DARKEN = 0.35
WET_ROUGHNESS = 0.12
LEAF_GAP_SCALE = 3.0  # 1/m: the noise of the gaps in a thinning crown (patches of ~0.2-0.4 m)
LEAF_GAP_RANGE = (0.3, 0.7)  # the noise's values mapped onto 0..1 (it rarely leaves this range)
LEAF_GAP_TOP = 0.995  # the mapped gap noise's top (strictly inside 0..1: cover 1 leaves no gap, 0 no leaf)

Colour = tuple[float, float, float]


class _Graph:
    """A material's node tree being built, with the small helpers the base colours use."""

    def __init__(self, material, cond_group):
        nt = material.node_tree
        for n in list(nt.nodes):
            nt.nodes.remove(n)
        self.new, self.link = nt.nodes.new, nt.links.new
        self.out = self.new("ShaderNodeOutputMaterial")
        self.cond = self.new("ShaderNodeGroup")
        self.cond.node_tree = cond_group
        tc = self.new("ShaderNodeTexCoord")
        self.coords = tc.outputs["Object"]

    def noise(self, scale, detail=4.0, rough=0.55):
        t = self.new("ShaderNodeTexNoise")
        t.inputs["Scale"].default_value = scale
        t.inputs["Detail"].default_value = detail
        t.inputs["Roughness"].default_value = rough
        self.link(self.coords, t.inputs["Vector"])
        return t.outputs["Fac"]

    def mix_col(self, fac, a, b):
        mx = self.new("ShaderNodeMix")
        mx.data_type = "RGBA"
        if isinstance(fac, float):
            mx.inputs["Factor"].default_value = fac
        else:
            self.link(fac, mx.inputs["Factor"])
        for sock, v in ((mx.inputs[6], a), (mx.inputs[7], b)):
            if isinstance(v, tuple):
                sock.default_value = (*v, 1.0)
            else:
                self.link(v, sock)
        return mx.outputs[2]

    @staticmethod
    def scaled(c, k):
        return tuple(min(1.0, x * k) for x in c)

    def varied(self, c, fac, lo=0.6, hi=1.4):
        return self.mix_col(fac, self.scaled(c, lo), self.scaled(c, hi))

    def seasonal(self, col_socket, autumn_socket):
        return self.mix_col(self.cond.outputs["season"], col_socket, autumn_socket)


# --- base colours, one per material ----------------------------------------------------------------

def _grass(scale: float, grows: bool = False):
    """Grass: fine blade noise over large patches, following the season; ``grows``: its length
    follows ``grass_length`` too (the meadow; the lawn is mown)."""
    def base(g: _Graph, c: Colour, foliage: bool):
        fine = g.noise(scale, 3.0, 0.7)
        patch = g.noise(0.35, 2.0, 0.5)
        mixf = g.new("ShaderNodeMath")
        mixf.operation = "MULTIPLY_ADD"
        g.link(fine, mixf.inputs[0]); g.link(patch, mixf.inputs[2])
        if grows:  # blade weight 0.6 + MEADOW_LENGTH_CONTRAST * length
            weight = g.new("ShaderNodeMath"); weight.operation = "MULTIPLY_ADD"
            g.link(g.cond.outputs["grass_length"], weight.inputs[0])
            weight.inputs[1].default_value = MEADOW_LENGTH_CONTRAST; weight.inputs[2].default_value = 0.6
            g.link(weight.outputs[0], mixf.inputs[1])
        else:
            mixf.inputs[1].default_value = 0.6
        mixf2 = g.new("ShaderNodeMath"); mixf2.operation = "SUBTRACT"  # fine noise centred on its mean 0.5
        g.link(mixf.outputs[0], mixf2.inputs[0])
        if grows:  # - 0.5 x weight (0.3 at length 0, the lawn's constant, bit for bit in float32)
            half = g.new("ShaderNodeMath"); half.operation = "MULTIPLY"
            g.link(weight.outputs[0], half.inputs[0]); half.inputs[1].default_value = 0.5
            g.link(half.outputs[0], mixf2.inputs[1])
        else:
            mixf2.inputs[1].default_value = 0.3
        fac = mixf2.outputs[0]
        colour = g.seasonal(g.varied(c, fac, 0.45, 1.5), g.varied(AUTUMN_GRASS, fac, 0.5, 1.5))
        if grows:
            dark = g.new("ShaderNodeMath"); dark.operation = "MULTIPLY"
            g.link(g.cond.outputs["grass_length"], dark.inputs[0]); dark.inputs[1].default_value = MEADOW_LENGTH_DARKEN
            colour = g.mix_col(dark.outputs[0], colour, (0.0, 0.0, 0.0))
        return colour
    return base


def _leaves(g: _Graph, c: Colour, foliage: bool):
    fac = g.noise(5.0, 4.0, 0.65)
    if foliage:
        return g.seasonal(g.varied(c, fac, 0.3, 1.8), g.varied(AUTUMN_LEAVES, fac, 0.4, 1.6))
    return g.varied(c, fac, 0.3, 1.8)


def _brick(g: _Graph, c: Colour, foliage: bool):
    b = g.new("ShaderNodeTexBrick")
    b.inputs["Color1"].default_value = (*g.scaled(c, 0.8), 1.0)
    b.inputs["Color2"].default_value = (*g.scaled(c, 1.15), 1.0)
    b.inputs["Mortar"].default_value = (0.55, 0.53, 0.5, 1.0)
    b.inputs["Scale"].default_value = 4.0
    b.inputs["Mortar Size"].default_value = 0.015
    g.link(g.coords, b.inputs["Vector"])
    return b.outputs["Color"]


def _wood(g: _Graph, c: Colour, foliage: bool):
    w = g.new("ShaderNodeTexWave")
    w.inputs["Scale"].default_value = 3.0
    w.inputs["Distortion"].default_value = 4.0
    g.link(g.coords, w.inputs["Vector"])
    return g.varied(c, w.outputs["Fac"], 0.7, 1.2)


def _stony(scale: float):
    def base(g: _Graph, c: Colour, foliage: bool):
        return g.varied(c, g.noise(scale, 4.0, 0.7), 0.55, 1.4)
    return base


def _plaster(g: _Graph, c: Colour, foliage: bool):
    return g.varied(c, g.noise(3.0, 3.0, 0.6), 0.85, 1.1)


def _glass(g: _Graph, c: Colour, foliage: bool):
    return g.mix_col(0.0, c, c)


def _painted(g: _Graph, c: Colour, foliage: bool):
    return g.varied(c, g.noise(8.0, 2.0, 0.5), 0.85, 1.1)


#: Base colour builder of each material: ``builder(graph, colour, foliage) -> colour socket``.
#: ``lawn``, ``meadow`` and ``glass`` are the renderer's own; the rest are
#: :data:`sfaloc.world.scene.MATERIALS`.
BASES: dict[str, Callable] = {
    "lawn": _grass(60.0),
    "meadow": _grass(35.0, grows=True),
    "leaves": _leaves,
    "brick": _brick,
    "wood": _wood,
    "stone": _stony(6.0),
    "gravel": _stony(25.0),
    "plaster": _plaster,
    "glass": _glass,
    "paint": _painted,
    "metal": _painted,
}


def _wet_darker(g: _Graph, base):
    """The ground's base colour darkened towards black by ``WET_DARKEN * wetness``."""
    dark = g.new("ShaderNodeMath"); dark.operation = "MULTIPLY"
    g.link(g.cond.outputs["wetness"], dark.inputs[0]); dark.inputs[1].default_value = WET_DARKEN
    return g.mix_col(dark.outputs[0], base, (0.0, 0.0, 0.0))


def _wet_film(g: _Graph, surface):
    """``surface`` with a water film's sharp, uncoloured reflection mixed in, of weight
    ``WET_GLOSS * wetness * Fresnel(WET_IOR)``."""
    gloss = g.new("ShaderNodeBsdfAnisotropic")  # the Glossy BSDF
    gloss.distribution = "GGX"
    gloss.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    gloss.inputs["Roughness"].default_value = WET_ROUGHNESS
    fresnel = g.new("ShaderNodeFresnel")
    fresnel.inputs["IOR"].default_value = WET_IOR
    w0 = g.new("ShaderNodeMath"); w0.operation = "MULTIPLY"
    g.link(g.cond.outputs["wetness"], w0.inputs[0]); w0.inputs[1].default_value = WET_GLOSS
    w = g.new("ShaderNodeMath"); w.operation = "MULTIPLY"
    g.link(w0.outputs[0], w.inputs[0]); g.link(fresnel.outputs[0], w.inputs[1])
    wet = g.new("ShaderNodeMixShader")
    g.link(w.outputs[0], wet.inputs[0]); g.link(surface, wet.inputs[1]); g.link(gloss.outputs[0], wet.inputs[2])
    return wet.outputs[0]


def _gated(g: _Graph, factor, condition: str, compare: str, threshold: float):
    """``factor`` times (``condition`` ``compare`` ``threshold``: 1 or 0), for an effect whose
    ``factor`` is 0 anyway where the comparison is false. The value is the same bit for bit
    (x 1 or 0 x 0), but Cycles folds constants when it compiles a shader: with the gate false
    the effect's nodes (its noise, a Transparent BSDF) are dropped, so they cost no time in a
    condition without the effect (``make bench``)."""
    gate = g.new("ShaderNodeMath"); gate.operation = compare
    g.link(g.cond.outputs[condition], gate.inputs[0]); gate.inputs[1].default_value = threshold
    out = g.new("ShaderNodeMath"); out.operation = "MULTIPLY"
    g.link(factor, out.inputs[0]); g.link(gate.outputs[0], out.inputs[1])
    return out.outputs[0]


def _leaf_gaps(g: _Graph, surface):
    """``surface`` made transparent where the gap noise exceeds ``leaf_cover`` (module docstring)."""
    gap = g.new("ShaderNodeMapRange"); gap.clamp = True
    g.link(g.noise(LEAF_GAP_SCALE, 3.0, 0.5), gap.inputs["Value"])
    gap.inputs["From Min"].default_value, gap.inputs["From Max"].default_value = LEAF_GAP_RANGE
    # strictly inside 0..1: cover 1 leaves no gap, cover 0 no leaf
    gap.inputs["To Min"].default_value, gap.inputs["To Max"].default_value = 0.005, LEAF_GAP_TOP
    bare = g.new("ShaderNodeMath"); bare.operation = "GREATER_THAN"  # 1 where noise > cover
    g.link(gap.outputs["Result"], bare.inputs[0]); g.link(g.cond.outputs["leaf_cover"], bare.inputs[1])
    holes = g.new("ShaderNodeMixShader")
    # no gap can exceed a cover of the gap's top value or more: the gate drops the gaps from the shader
    g.link(_gated(g, bare.outputs[0], "leaf_cover", "LESS_THAN", LEAF_GAP_TOP), holes.inputs[0])
    g.link(surface, holes.inputs[1])
    g.link(g.new("ShaderNodeBsdfTransparent").outputs[0], holes.inputs[2])
    return holes.outputs[0]


class Shaders:
    """The condition node group and the materials of one Blender scene (each made once)."""

    def __init__(self, bpy):
        self._bpy = bpy
        self._materials: dict[tuple, object] = {}
        g = bpy.data.node_groups.new("condition", "ShaderNodeTree")
        out = g.nodes.new("NodeGroupOutput")
        self._values = {}
        for i, name in enumerate(CONDITION_INPUTS):
            g.interface.new_socket(name, in_out="OUTPUT", socket_type="NodeSocketFloat")
            v = g.nodes.new("ShaderNodeValue")
            v.outputs[0].default_value = 0.0
            g.links.new(v.outputs[0], out.inputs[i])
            self._values[name] = v
        self._group = g

    def set_condition(self, **values: float) -> None:
        """Set the shared inputs (:data:`CONDITION_INPUTS`)."""
        for name, value in values.items():
            self._values[name].outputs[0].default_value = value

    def material(self, kind: str, colour: Colour, foliage: bool = False):
        """The material ``kind`` (a key of :data:`BASES`) in ``colour``; made on first use."""
        key = (kind, tuple(round(c, 4) for c in colour), foliage)
        if key in self._materials:
            return self._materials[key]
        if kind not in BASES:
            raise ValueError(f"no material graph for {kind!r}; known: {', '.join(BASES)}")
        m = self._bpy.data.materials.new(f"{kind}{len(self._materials)}")
        # the fog's haze is an emission on every surface: not a lamp to sample (RENDER_VERSION 4),
        # else in fog every mesh joins the lights and a frame costs half as much again
        m.cycles.emission_sampling = "NONE"
        g = _Graph(m, self._group)
        N, L, cond = g.new, g.link, g.cond
        base = BASES[kind](g, tuple(colour), foliage)
        if kind in GROUND_MATERIALS:
            base = _wet_darker(g, base)

        # snow on upward-facing surfaces, patchy, amount from the condition group
        geo = N("ShaderNodeNewGeometry")
        sep = N("ShaderNodeSeparateXYZ")
        L(geo.outputs["Normal"], sep.inputs[0])
        up = N("ShaderNodeMapRange")
        L(sep.outputs["Z"], up.inputs["Value"])
        up.inputs["From Min"].default_value = 0.45
        up.inputs["From Max"].default_value = 0.85
        patchy = N("ShaderNodeMath"); patchy.operation = "MULTIPLY_ADD"  # snow*1.6 - 0.6*noise
        L(cond.outputs["snow"], patchy.inputs[0]); patchy.inputs[1].default_value = 1.6
        neg = N("ShaderNodeMath"); neg.operation = "MULTIPLY"
        L(g.noise(1.5, 3.0, 0.5), neg.inputs[0]); neg.inputs[1].default_value = -0.6
        L(neg.outputs[0], patchy.inputs[2])
        amount = N("ShaderNodeMath"); amount.operation = "MULTIPLY"; amount.use_clamp = True
        L(up.outputs["Result"], amount.inputs[0]); L(patchy.outputs[0], amount.inputs[1])
        col = g.mix_col(_gated(g, amount.outputs[0], "snow", "GREATER_THAN", 0.0), base, SNOW_COLOUR)

        if kind == "glass":
            bsdf = N("ShaderNodeBsdfPrincipled")
            bsdf.inputs["Roughness"].default_value = 0.15
            L(col, bsdf.inputs["Base Color"])
        else:
            bsdf = N("ShaderNodeBsdfDiffuse")
            L(col, bsdf.inputs["Color"])
        surface = bsdf.outputs[0]
        if kind in GROUND_MATERIALS:
            surface = _wet_film(g, surface)

        # fog: mix towards a haze emission with 1 - exp(-density * distance)
        cam = N("ShaderNodeCameraData")
        m1 = N("ShaderNodeMath"); m1.operation = "MULTIPLY"
        L(cam.outputs["View Distance"], m1.inputs[0]); L(cond.outputs["fog_density"], m1.inputs[1])
        m2 = N("ShaderNodeMath"); m2.operation = "MULTIPLY"
        L(m1.outputs[0], m2.inputs[0]); m2.inputs[1].default_value = -1.0
        e = N("ShaderNodeMath"); e.operation = "EXPONENT"
        L(m2.outputs[0], e.inputs[0])
        f = N("ShaderNodeMath"); f.operation = "SUBTRACT"
        f.inputs[0].default_value = 1.0; L(e.outputs[0], f.inputs[1])
        em = N("ShaderNodeEmission")
        em.inputs["Color"].default_value = (*FOG_COLOUR, 1.0)
        L(cond.outputs["fog_strength"], em.inputs["Strength"])
        ms = N("ShaderNodeMixShader")
        L(f.outputs[0], ms.inputs[0]); L(surface, ms.inputs[1]); L(em.outputs[0], ms.inputs[2])
        surface = ms.outputs[0]
        if foliage:  # after the fog: what is seen through a gap gets its own
            surface = _leaf_gaps(g, surface)
        L(surface, g.out.inputs["Surface"])
        self._materials[key] = m
        return m
