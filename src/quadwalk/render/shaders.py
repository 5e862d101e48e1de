"""GLSL 3.30 sources of the renderer: the dog, its shadow depth pass, the ground and
path ribbons, and the FXAA post pass.

The dog's vertex shader takes world positions and normals already skinned on
the CPU (:class:`quadwalk.skinning.Skin`, the same linear blend skinning as
the glTF export), so the GPU only transforms and shades. All colours are
linear RGB; the fragment shaders tone map and gamma encode to sRGB-ish output.
"""

from __future__ import annotations

LIGHTING = """
uniform sampler2DShadow u_shadow;
uniform vec3 u_sun;      // unit vector toward the sun
uniform vec3 u_eye;
uniform vec3 u_sky;      // linear fog / sky colour
uniform float u_fog;     // fog density, 1/m
uniform float u_texel;   // shadow-map texel, in shadow uv units

const vec2 TAPS[4] = vec2[](vec2(-0.5, -1.5), vec2(1.5, -0.5), vec2(0.5, 1.5), vec2(-1.5, 0.5));

float sun_visibility(vec4 lp, float bias) {
    vec3 p = lp.xyz / lp.w * 0.5 + 0.5;
    if (p.x <= 0.0 || p.x >= 1.0 || p.y <= 0.0 || p.y >= 1.0 || p.z >= 1.0) return 1.0;
    float sum = 0.0;
    for (int i = 0; i < 4; i++) {  // each tap is a bilinear 2x2 comparison
        sum += texture(u_shadow, vec3(p.xy + TAPS[i] * 1.2 * u_texel, p.z - bias));
    }
    return 0.25 * sum;
}

vec3 shade(vec3 albedo, vec3 n, vec3 pos, float vis, float shine) {
    vec3 sun_col = vec3(1.00, 0.95, 0.86) * 2.0;
    vec3 sky_col = vec3(0.55, 0.65, 0.85) * 0.55;
    vec3 bounce = vec3(0.45, 0.42, 0.36) * 0.35;
    float ndl = max(dot(n, u_sun), 0.0);
    vec3 amb = mix(bounce, sky_col, 0.5 + 0.5 * n.z);
    vec3 v = normalize(u_eye - pos);
    vec3 h = normalize(v + u_sun);
    float spec = shine * pow(max(dot(n, h), 0.0), 24.0) * ndl * vis;
    float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.12;
    vec3 c = albedo * (sun_col * ndl * vis + amb) + spec * sun_col * 0.25 + rim * sky_col;
    float d = length(u_eye - pos);
    float f = 1.0 - exp(-u_fog * d);
    c = mix(c, u_sky, clamp(f, 0.0, 1.0));
    return sqrt(c / (1.0 + 0.15 * c));  // gentle tone map, gamma 2
}
"""

DOG_VS = """
#version 330
uniform mat4 u_vp;
uniform mat4 u_light_vp;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_color;
out vec3 v_pos;
out vec3 v_normal;
out vec3 v_color;
out vec4 v_light;
void main() {
    v_pos = in_pos;
    v_normal = in_normal;
    v_color = in_color;
    v_light = u_light_vp * vec4(in_pos, 1.0);
    gl_Position = u_vp * vec4(in_pos, 1.0);
}
"""

DOG_FS = (
    """
#version 330
in vec3 v_pos;
in vec3 v_normal;
in vec3 v_color;
in vec4 v_light;
out vec4 f_color;
"""
    + LIGHTING
    + """
void main() {
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;
    float bias = 0.0015 + 0.004 * (1.0 - abs(dot(n, u_sun)));
    float vis = sun_visibility(v_light, bias);
    f_color = vec4(shade(v_color, n, v_pos, vis, 0.35), 1.0);
}
"""
)

DEPTH_FS = """
#version 330
void main() {}
"""

GROUND_VS = """
#version 330
uniform mat4 u_vp;
uniform mat4 u_light_vp;
uniform vec3 u_eye;
uniform vec2 u_viewport;  // pixels
in vec3 in_pos;           // on ribbons: the centre line
in vec4 in_side;          // ribbon: unit sideways (xy), half width (z, m), min pixels (w)
in vec3 in_color;
out vec3 v_pos;
out vec3 v_color;
out vec4 v_light;

vec3 screen(vec3 p) {
    vec4 c = u_vp * vec4(p, 1.0);
    return vec3(c.xy / c.w * 0.5 * u_viewport, c.w);
}

void main() {
    // Ribbons never get thinner than in_side.w pixels across on screen, so
    // far-away lines stay continuous instead of breaking into dashes: the
    // on-screen width per metre of sideways offset, measured across the line's
    // on-screen direction, sets the least half width.
    float half_w = in_side.z;
    if (in_side.w > 0.0) {
        vec3 n = vec3(in_side.xy, 0.0);
        vec3 d = vec3(in_side.y, -in_side.x, 0.0);
        float eps = 1e-3 * length(u_eye - in_pos) + 1e-4;
        vec3 s0 = screen(in_pos);
        vec3 sn = screen(in_pos + n * eps);
        vec3 sd = screen(in_pos + d * eps);
        if (s0.z > 0.0 && sn.z > 0.0 && sd.z > 0.0) {
            vec2 a = (sn.xy - s0.xy) / eps;
            vec2 b = normalize(sd.xy - s0.xy + vec2(1e-9, 0.0));
            float px_per_m = abs(a.x * b.y - a.y * b.x);
            half_w = max(half_w, 0.5 * in_side.w / max(px_per_m, 1e-3));
        }
    }
    vec3 p = in_pos + vec3(in_side.xy * half_w, 0.0);
    v_pos = p;
    v_color = in_color;
    v_light = u_light_vp * vec4(p, 1.0);
    gl_Position = u_vp * vec4(p, 1.0);
}
"""

GROUND_FS = (
    """
#version 330
uniform float u_grid;     // 1 on the ground plane, 0 on the path ribbons
uniform vec3 u_grid_color;
in vec3 v_pos;
in vec3 v_color;
in vec4 v_light;
out vec4 f_color;
"""
    + LIGHTING
    + """
void main() {
    vec3 albedo = v_color;
    if (u_grid > 0.5) {
        vec2 g = abs(fract(v_pos.xy + 0.5) - 0.5) / fwidth(v_pos.xy);
        float line = 1.0 - clamp(min(g.x, g.y) - 0.5, 0.0, 1.0);
        albedo = mix(albedo, u_grid_color, line * 0.8);
    }
    float vis = sun_visibility(v_light, 0.0008);
    f_color = vec4(shade(albedo, vec3(0.0, 0.0, 1.0), v_pos, vis, 0.0), 1.0);
}
"""
)


POST_VS = """
#version 330
out vec2 v_uv;
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);  // one full-screen triangle
    v_uv = p;
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
"""

# FXAA (after Lottes' FXAA 3 "console" variant): one pass over the resolved
# frame that blends along detected edges.
FXAA_FS = """
#version 330
uniform sampler2D u_frame;
uniform vec2 u_rcp;   // 1 / frame size
in vec2 v_uv;
out vec4 f_color;
void main() {
    const vec3 L = vec3(0.299, 0.587, 0.114);
    vec3 m = texture(u_frame, v_uv).rgb;
    float lnw = dot(texture(u_frame, v_uv + vec2(-1.0, -1.0) * u_rcp).rgb, L);
    float lne = dot(texture(u_frame, v_uv + vec2(1.0, -1.0) * u_rcp).rgb, L);
    float lsw = dot(texture(u_frame, v_uv + vec2(-1.0, 1.0) * u_rcp).rgb, L);
    float lse = dot(texture(u_frame, v_uv + vec2(1.0, 1.0) * u_rcp).rgb, L);
    float lm = dot(m, L);
    float lmin = min(lm, min(min(lnw, lne), min(lsw, lse)));
    float lmax = max(lm, max(max(lnw, lne), max(lsw, lse)));
    if (lmax - lmin < max(0.03, lmax * 0.1)) { f_color = vec4(m, 1.0); return; }
    vec2 dir = vec2(-((lnw + lne) - (lsw + lse)), (lnw + lsw) - (lne + lse));
    float reduce = max((lnw + lne + lsw + lse) * 0.03125, 1.0 / 128.0);
    float rcp_min = 1.0 / (min(abs(dir.x), abs(dir.y)) + reduce);
    dir = clamp(dir * rcp_min, -8.0, 8.0) * u_rcp;
    vec3 a = 0.5 * (texture(u_frame, v_uv + dir * (1.0 / 3.0 - 0.5)).rgb
                  + texture(u_frame, v_uv + dir * (2.0 / 3.0 - 0.5)).rgb);
    vec3 b = 0.5 * a + 0.25 * (texture(u_frame, v_uv - 0.5 * dir).rgb
                             + texture(u_frame, v_uv + 0.5 * dir).rgb);
    float lb = dot(b, L);
    f_color = vec4((lb < lmin || lb > lmax) ? a : b, 1.0);
}
"""
