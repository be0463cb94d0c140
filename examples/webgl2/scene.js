// scene.js: what both pages share: the scene JSON, the shader files, the camera matrices
// (docs/shaders.md: right-handed, -z forward, vertical fov in degrees, aspect = width / height,
// column-major Float32Arrays as uniformMatrix*fv takes them) and the result the test reads.

/** The variants and the dist files each one draws with. */
export const VARIANTS = ["gouraud", "phong", "blinn-phong"];

/**
 * The page's query: ?scene=URL&variant=NAME&target=auto|rgba8&glsl=URL, or &program=URL for an
 * export of `phongpack export` (its program table as JSON: the two files' URLs and the app's
 * names for ours; examples/webgl2/export_scene.py's program_json). All optional.
 */
export function query() {
  const q = new URLSearchParams(location.search);
  const variant = q.get("variant") || "phong";
  if (!VARIANTS.includes(variant)) throw new Error(`variant: expected one of ${VARIANTS.join(", ")}; got ${variant}`);
  const target = q.get("target") || "auto";
  if (!["auto", "rgba8"].includes(target)) throw new Error(`target: expected auto or rgba8; got ${target}`);
  return {
    scene: q.get("scene") || "scene.json",
    variant,
    target,
    glsl: q.get("glsl") || "../../glsl/dist/300es/",
    program: q.get("program"),
  };
}

async function text(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return r.text();
}

/** The scene JSON (examples/webgl2/export_scene.py writes it). */
export async function loadScene(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return r.json();
}

/**
 * {vert, frag, uniform, attribute}: the two files' text as they are (glsl/dist/300es/<variant>,
 * or the export the query's program names), and uniform(ours) / attribute(ours): the program's
 * name for one of ours (the export's renames; ours where it has none).
 */
export async function loadShaders(q) {
  let urls = [`${q.glsl}${q.variant}.vert`, `${q.glsl}${q.variant}.frag`], names = { uniforms: {}, attributes: {} };
  if (q.program) {
    const r = await fetch(q.program);
    if (!r.ok) throw new Error(`${q.program}: HTTP ${r.status}`);
    names = await r.json();
    const table = new URL(q.program, location.href);  // the files' URLs are relative to the table's
    urls = [new URL(names.vertex, table).href, new URL(names.fragment, table).href];
  }
  const [vert, frag] = await Promise.all(urls.map(text));
  return {
    vert, frag,
    uniform: (ours) => names.uniforms[ours] || ours,
    attribute: (ours) => names.attributes[ours] || ours,
  };
}

/** The diffuse map's texels for upload: RGBA8, the bottom row first (GL's first row), so that
 * t = 0 is the bottom of the image as the harness uploads it; null when the scene has none. */
export function diffuseTexels(scene) {
  const map = scene.diffuse_map;
  if (!map) return null;
  const raw = atob(map.rgba), top = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; ++i) top[i] = raw.charCodeAt(i);
  return { width: map.width, height: map.height, data: flipRows(top, map.width, map.height) };
}

/** The options' per-light arrays, flattened for uniform1iv / uniform3fv (PP_LIGHT_TYPES). */
export function lightTypeArrays(lights) {
  return {
    type: new Int32Array(lights.map((l) => l.type || 0)),
    direction: new Float32Array(lights.flatMap((l) => l.direction || [0, 0, 0])),
    spot: new Float32Array(lights.flatMap((l) => l.spot || [0, 0, 0])),
  };
}

function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function unit(a) { const l = Math.hypot(a[0], a[1], a[2]); return [a[0] / l, a[1] / l, a[2] / l]; }

/** World -> eye, (16,) column-major: the camera at the origin looking down -z, up +y. */
export function lookAt(eye, target, up) {
  const f = unit(sub(target, eye));
  const s = unit(cross(f, up));
  const u = cross(s, f);
  // Rows of the rotation are s, u, -f; the columns below are written one after the other.
  return [s[0], u[0], -f[0], 0,
          s[1], u[1], -f[1], 0,
          s[2], u[2], -f[2], 0,
          -dot(s, eye), -dot(u, eye), dot(f, eye), 1];
}

/** Eye -> clip, (16,) column-major: the OpenGL perspective (gluPerspective). */
export function perspective(fovYDeg, aspect, near, far) {
  const f = 1 / Math.tan((fovYDeg * Math.PI) / 360);
  return [f / aspect, 0, 0, 0,
          0, f, 0, 0,
          0, 0, (far + near) / (near - far), -1,
          0, 0, (2 * far * near) / (near - far), 0];
}

/** (9,) column-major inverse-transpose of the upper 3x3 of a (16,) column-major matrix. */
export function normalMatrix(m) {
  // a[r][c] of the 3x3 block; the inverse-transpose is the cofactor matrix over the determinant.
  const a = (r, c) => m[c * 4 + r];
  const cof = (r, c) => {
    const rs = [0, 1, 2].filter((i) => i !== r), cs = [0, 1, 2].filter((i) => i !== c);
    const minor = a(rs[0], cs[0]) * a(rs[1], cs[1]) - a(rs[0], cs[1]) * a(rs[1], cs[0]);
    return (r + c) % 2 ? -minor : minor;
  };
  const det = a(0, 0) * cof(0, 0) + a(0, 1) * cof(0, 1) + a(0, 2) * cof(0, 2);
  const out = new Array(9);
  for (let c = 0; c < 3; ++c) for (let r = 0; r < 3; ++r) out[c * 3 + r] = cof(r, c) / det;
  return out;
}

/** The camera's view and projection, (16,) column-major each, for a width x height image. */
export function cameraMatrices(scene) {
  const c = scene.camera;
  return {
    view: lookAt(c.eye, c.target, c.up),
    projection: perspective(c.fov_y, scene.width / scene.height, c.near, c.far),
  };
}

/** Rows reversed: GL reads the bottom row first, the result holds row 0 at the top. */
export function flipRows(pixels, width, height) {
  const row = width * 4, out = new pixels.constructor(pixels.length);
  for (let y = 0; y < height; ++y) out.set(pixels.subarray((height - 1 - y) * row, (height - y) * row), y * row);
  return out;
}

/** Base64 of a typed array's bytes (little-endian, as the machine holds them). */
export function base64(array) {
  const bytes = new Uint8Array(array.buffer, array.byteOffset, array.byteLength);
  let s = "";
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(s);
}

/** Runs main() and publishes window.result, or window.pageError with the message. */
export function run(main) {
  main().then((result) => { window.result = result; }, (err) => {
    window.pageError = String(err && err.stack ? err.stack : err);
    document.body.append(window.pageError);
  });
}
