// three-page.js: the same 300 es files drawn by three.js (RawShaderMaterial, PerspectiveCamera,
// a float WebGLRenderTarget), read back with readRenderTargetPixels.
import * as THREE from "three";
import { base64, cameraMatrices, diffuseTexels, flipRows, lightTypeArrays, loadScene, loadShaders, normalMatrix, query,
  run } from "./scene.js";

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
  const [scene, src] = await Promise.all([loadScene(q.scene), loadShaders(q)]);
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
  // three binds attributes by name: the shaders' a_position (location 0) and a_normal (location 1),
  // or the export's names for them (position and normal, three's own, in docs/shaders.md's example).
  const attribute = src.attribute;
  geometry.setAttribute(attribute("a_position"), new THREE.Float32BufferAttribute(scene.positions, 3));
  geometry.setAttribute(attribute("a_normal"), new THREE.Float32BufferAttribute(scene.normals, 3));
  if (scene.texcoords) geometry.setAttribute(attribute("a_texcoord"), new THREE.Float32BufferAttribute(scene.texcoords, 2));
  geometry.setIndex(new THREE.Uint32BufferAttribute(scene.indices, 1));

  const model = new THREE.Matrix4().fromArray(scene.model);  // column-major, as three stores it
  const m = scene.material;
  const ours = {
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
    // PP_OUTPUT: the exposure (the tone map and the encoding are compiled into the export).
    u_exposure: { value: scene.output ? scene.output.exposure : 1.0 },
  };
  if (scene.lights.length) {
    // Flat (3 N,) arrays: three hands a number array to uniform3fv as it is (N < MAX_LIGHTS is fine).
    for (const key of ["position", "ambient", "diffuse", "specular", "attenuation"]) {
      ours[`u_light_${key}`] = { value: new Float32Array(scene.lights.flatMap((l) => l[key])) };
    }
    // PP_LIGHT_TYPES: each light's type, unit axis and cone.
    const typed = lightTypeArrays(scene.lights);
    ours.u_light_type = { value: typed.type };
    ours.u_light_direction = { value: typed.direction };
    ours.u_light_spot = { value: typed.spot };
  }
  // PP_DIFFUSE_MAP: a DataTexture three uploads as SRGB8_ALPHA8 (SRGBColorSpace, 8-bit), LINEAR
  // both ways, no mipmaps, REPEAT, the rows as given (bottom first: flipY stays false).
  const texels = diffuseTexels(scene);
  if (texels) {
    const map = new THREE.DataTexture(texels.data, texels.width, texels.height, THREE.RGBAFormat, THREE.UnsignedByteType);
    map.colorSpace = THREE.SRGBColorSpace;
    map.minFilter = map.magFilter = THREE.LinearFilter;
    map.generateMipmaps = false;
    map.wrapS = map.wrapT = THREE.RepeatWrapping;
    map.needsUpdate = true;
    ours.u_diffuse_map = { value: map };
  }
  // Each under the program's name for it (an export may have renamed ours to three's own).
  const uniforms = Object.fromEntries(Object.entries(ours).map(([name, u]) => [src.uniform(name), u]));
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
  // The model matrix is the object's too: three sets a uniform named modelMatrix to the object's
  // matrixWorld on every draw, so an export that renamed u_model to it gets the same matrix.
  mesh.matrixAutoUpdate = false;
  mesh.matrix.copy(model);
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
  const mine = cameraMatrices(scene);
  const delta = (a, b) => Math.max(...a.map((x, i) => Math.abs(x - b[i])));
  return {
    width, height, float,
    data: base64(flipRows(pixels, width, height)),
    view: Array.from(camera.matrixWorldInverse.elements),
    projection: Array.from(camera.projectionMatrix.elements),
    viewDelta: delta(Array.from(camera.matrixWorldInverse.elements), mine.view),
    projectionDelta: delta(Array.from(camera.projectionMatrix.elements), mine.projection),
    normalMatrixDelta: delta(Array.from(ours.u_normal_matrix.value.elements), normalMatrix(scene.model)),
    threeRevision: THREE.REVISION,
  };
}

run(main);
