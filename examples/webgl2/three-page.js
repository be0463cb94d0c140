// three-page.js: the same 300 es files drawn by three.js (RawShaderMaterial, PerspectiveCamera,
// a float WebGLRenderTarget), read back with readRenderTargetPixels.
import * as THREE from "three";
import { base64, cameraMatrices, flipRows, loadScene, loadShaders, normalMatrix, query, run } from "./scene.js";

/**
 * The file's text without its `#version 300 es` line. With glslVersion: THREE.GLSL3 three puts
 * `#version 300 es` first itself and then its own `#define SHADER_TYPE` / `SHADER_NAME` lines,
 * so the file's #version would no longer be the first line (a compile error). The dist file
 * itself stays as it is; only the text handed to three loses that line.
 */
export function withoutVersion(source) {
  return source.replace(/^\s*#version[^\n]*\n/, "");
}

function v3(a) { return new THREE.Vector3(a[0], a[1], a[2]); }

async function main() {
  const q = query();
  const [scene, src] = await Promise.all([loadScene(q.scene), loadShaders(q.glsl, q.variant)]);
  const { width, height } = scene;
  const canvas = document.getElementById("canvas");
  // premultipliedAlpha: false, or three multiplies the clear colour by its alpha (0) and clears to
  // (0, 0, 0, 0); the plain page clears to (background, 0) and the two must agree bit for bit.
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, premultipliedAlpha: false });
  renderer.sortObjects = false;  // one mesh; sorting would ask for a "position" attribute

  const camera = new THREE.PerspectiveCamera(scene.camera.fov_y, width / height, scene.camera.near, scene.camera.far);
  camera.position.copy(v3(scene.camera.eye));
  camera.up.copy(v3(scene.camera.up));
  camera.lookAt(v3(scene.camera.target));
  camera.updateMatrixWorld();
  camera.updateProjectionMatrix();

  const geometry = new THREE.BufferGeometry();
  // three binds attributes by name: the shaders' a_position (location 0) and a_normal (location 1).
  geometry.setAttribute("a_position", new THREE.Float32BufferAttribute(scene.positions, 3));
  geometry.setAttribute("a_normal", new THREE.Float32BufferAttribute(scene.normals, 3));
  geometry.setIndex(new THREE.Uint32BufferAttribute(scene.indices, 1));

  const model = new THREE.Matrix4().fromArray(scene.model);  // column-major, as three stores it
  const m = scene.material;
  const uniforms = {
    u_model: { value: model },
    u_view: { value: camera.matrixWorldInverse },  // three keeps it up to date in render()
    u_projection: { value: camera.projectionMatrix },
    u_normal_matrix: { value: new THREE.Matrix3().getNormalMatrix(model) },
    u_eye: { value: v3(scene.camera.eye) },
    u_material_ambient: { value: v3(m.ambient) },
    u_material_diffuse: { value: v3(m.diffuse) },
    u_material_specular: { value: v3(m.specular) },
    u_material_shininess: { value: m.shininess },
    u_material_emission: { value: v3(m.emission) },
    u_light_count: { value: scene.lights.length },
  };
  if (scene.lights.length) {
    // Flat (3 N,) arrays: three hands a number array to uniform3fv as it is (N < MAX_LIGHTS is fine).
    for (const key of ["position", "ambient", "diffuse", "specular", "attenuation"]) {
      uniforms[`u_light_${key}`] = { value: new Float32Array(scene.lights.flatMap((l) => l[key])) };
    }
  }
  const material = new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: withoutVersion(src.vert),
    fragmentShader: withoutVersion(src.frag),
    uniforms,
    side: THREE.DoubleSide,       // no culling, as the harness draws
    depthFunc: THREE.LessDepth,   // GL_LESS, as the harness draws
  });
  const mesh = new THREE.Mesh(geometry, material);
  mesh.frustumCulled = false;  // no "position" attribute for a bounding sphere
  mesh.matrixAutoUpdate = false;  // u_model carries the model matrix; the object stays at identity
  const world = new THREE.Scene();
  world.add(mesh);

  const float = q.target === "auto" && renderer.extensions.has("EXT_color_buffer_float");
  const target = new THREE.WebGLRenderTarget(width, height, {
    type: float ? THREE.FloatType : THREE.UnsignedByteType, format: THREE.RGBAFormat, depthBuffer: true,
    minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, generateMipmaps: false,
  });
  const bg = scene.background;
  // Linear values as they are: a render target (NoColorSpace) gets no colour-space conversion.
  renderer.setClearColor(new THREE.Color(bg[0], bg[1], bg[2]), 0);
  renderer.setRenderTarget(target);
  renderer.render(world, camera);
  const pixels = float ? new Float32Array(width * height * 4) : new Uint8Array(width * height * 4);
  renderer.readRenderTargetPixels(target, 0, 0, width, height, pixels);
  const gl = renderer.getContext();
  const glErr = gl.getError();
  if (glErr !== gl.NO_ERROR) throw new Error(`GL error 0x${glErr.toString(16)}`);

  // three's camera against the pages' own look-at and perspective (docs/shaders.md).
  const ours = cameraMatrices(scene);
  const delta = (a, b) => Math.max(...a.map((x, i) => Math.abs(x - b[i])));
  return {
    width, height, float,
    data: base64(flipRows(pixels, width, height)),
    view: Array.from(camera.matrixWorldInverse.elements),
    projection: Array.from(camera.projectionMatrix.elements),
    viewDelta: delta(Array.from(camera.matrixWorldInverse.elements), ours.view),
    projectionDelta: delta(Array.from(camera.projectionMatrix.elements), ours.projection),
    normalMatrixDelta: delta(Array.from(uniforms.u_normal_matrix.value.elements), normalMatrix(scene.model)),
    threeRevision: THREE.REVISION,
  };
}

run(main);
