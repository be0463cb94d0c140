// webgl2.js: the phongpack 300 es shaders in plain WebGL2, drawn into a float target and read back.
// The dist files (or an export) are compiled exactly as they are; every uniform of docs/shaders.md
// is set by hand, under the export's names where it renamed ours. Files with the light block of
// `phongpack export --lights ubo` get their lights as one buffer.
import { base64, cameraMatrices, diffuseTexels, flipRows, lightTypeArrays, loadScene, loadShaders, normalMatrix, query,
  run } from "./scene.js";

function compile(gl, type, source, name) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(`${name}: ${gl.getShaderInfoLog(shader)}`);
  return shader;
}

function link(gl, vert, frag, variant) {
  const prog = gl.createProgram();
  gl.attachShader(prog, compile(gl, gl.VERTEX_SHADER, vert, `${variant}.vert`));
  gl.attachShader(prog, compile(gl, gl.FRAGMENT_SHADER, frag, `${variant}.frag`));
  gl.linkProgram(prog);
  if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(`${variant}: ${gl.getProgramInfoLog(prog)}`);
  return prog;
}

function buffer(gl, target, data) {
  const b = gl.createBuffer();
  gl.bindBuffer(target, b);
  gl.bufferData(target, data, gl.STATIC_DRAW);
  return b;
}

/** The colour target: RGBA32F where EXT_color_buffer_float allows it, else RGBA8 (clamped to [0, 1]). */
function target(gl, width, height, wantFloat) {
  const float = wantFloat && gl.getExtension("EXT_color_buffer_float") !== null;
  const color = gl.createRenderbuffer();
  gl.bindRenderbuffer(gl.RENDERBUFFER, color);
  gl.renderbufferStorage(gl.RENDERBUFFER, float ? gl.RGBA32F : gl.RGBA8, width, height);
  const depth = gl.createRenderbuffer();
  gl.bindRenderbuffer(gl.RENDERBUFFER, depth);
  gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, width, height);
  const fbo = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
  gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.RENDERBUFFER, color);
  gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
  const status = gl.checkFramebufferStatus(gl.FRAMEBUFFER);
  if (status !== gl.FRAMEBUFFER_COMPLETE) throw new Error(`framebuffer incomplete: 0x${status.toString(16)}`);
  return { fbo, float };
}

/** Light arrays flattened to (3 N,) for uniform3fv. */
function lightArray(lights, key) {
  return new Float32Array(lights.flatMap((l) => l[key]));
}

// [docs:lightblock]
/**
 * The uniform block PPLights of `phongpack export --lights ubo` (docs/shaders.md, "The light
 * block"), packed as std140 lays it out: u_light_count (an int) in the first 4 of 16 bytes, then
 * position, ambient, diffuse, specular and attenuation, and with `typed` (--option light-types)
 * type, direction and spot, each maxLights elements of four 4-byte words (x, y, z and padding;
 * the type an int in the first): 16 + 80 maxLights bytes, 16 + 128 maxLights typed.
 */
export function packLightBlock(lights, maxLights, typed = false) {
  const keys = ["position", "ambient", "diffuse", "specular", "attenuation", ...(typed ? ["type", "direction", "spot"] : [])];
  const data = new Float32Array(4 + 4 * keys.length * maxLights); // zeros: the padding and the unused slots
  const ints = new Int32Array(data.buffer);
  ints[0] = lights.length; // u_light_count, byte 0
  keys.forEach((key, k) => {
    // Array k starts at byte 16 + 16 k maxLights; light i's element 16 i bytes into it.
    lights.forEach((light, i) => {
      const at = 4 + 4 * (k * maxLights + i);
      if (key === "type") ints[at] = light.type || 0;
      else data.set(light[key] || [0, 0, 0], at);
    });
  });
  return data;
}

/** Fills the program's block (PPLights, or the export's name for it) from `lights` and binds it at
 * binding point 0: GLSL ES 3.00 has no layout(binding = ...), so the app points the block there. */
function setLightBlock(gl, prog, index, lights, typeName) {
  const size = gl.getActiveUniformBlockParameter(prog, index, gl.UNIFORM_BLOCK_DATA_SIZE);
  // Whether the block holds the light-type arrays, asked of the GL by name (typeName: the
  // program's name for u_light_type): the size alone cannot tell (with them, 5 lights take the
  // bytes 8 take without).
  const found = gl.getUniformIndices(prog, [`${typeName}[0]`, typeName]);
  const typed = found.some((i) => i !== gl.INVALID_INDEX);
  const maxLights = (size - 16) / (typed ? 128 : 80); // 80 bytes a light, 128 with the light-type arrays
  if (!Number.isInteger(maxLights)) throw new Error(`light block: ${size} bytes; expected 16 + 80 N or 16 + 128 N`);
  if (lights.length > maxLights) throw new Error(`light block: ${lights.length} lights; it holds ${maxLights}`);
  const ubo = gl.createBuffer();
  gl.bindBuffer(gl.UNIFORM_BUFFER, ubo);
  gl.bufferData(gl.UNIFORM_BUFFER, packLightBlock(lights, maxLights, typed), gl.STATIC_DRAW);
  gl.uniformBlockBinding(prog, index, 0);
  gl.bindBufferBase(gl.UNIFORM_BUFFER, 0, ubo);
}
// [/docs]

async function main() {
  const q = query();
  const [scene, src] = await Promise.all([loadScene(q.scene), loadShaders(q)]);
  const { width, height } = scene;
  const canvas = document.getElementById("canvas");
  canvas.width = width;
  canvas.height = height;
  const gl = canvas.getContext("webgl2", { antialias: false });
  if (!gl) throw new Error("WebGL2 is not available");
  const prog = link(gl, src.vert, src.frag, q.variant);
  gl.useProgram(prog);

  // Attributes at the locations the shaders fix: positions 0, normals 1 (texture coordinates 2).
  const vao = gl.createVertexArray();
  gl.bindVertexArray(vao);
  buffer(gl, gl.ARRAY_BUFFER, new Float32Array(scene.positions));
  gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
  gl.enableVertexAttribArray(0);
  buffer(gl, gl.ARRAY_BUFFER, new Float32Array(scene.normals));
  gl.vertexAttribPointer(1, 3, gl.FLOAT, false, 0, 0);
  gl.enableVertexAttribArray(1);
  if (scene.texcoords) {
    buffer(gl, gl.ARRAY_BUFFER, new Float32Array(scene.texcoords));
    gl.vertexAttribPointer(2, 2, gl.FLOAT, false, 0, 0);
    gl.enableVertexAttribArray(2);
  }
  buffer(gl, gl.ELEMENT_ARRAY_BUFFER, new Uint32Array(scene.indices));

  // A uniform of ours under the program's name for it (a location of null makes the call a no-op:
  // a program without an option has none of its uniforms).
  const u = (ours) => gl.getUniformLocation(prog, src.uniform(ours));
  const { view, projection } = cameraMatrices(scene);
  // Column-major data: transpose false.
  gl.uniformMatrix4fv(u("u_model"), false, new Float32Array(scene.model));
  gl.uniformMatrix4fv(u("u_view"), false, new Float32Array(view));
  gl.uniformMatrix4fv(u("u_projection"), false, new Float32Array(projection));
  gl.uniformMatrix3fv(u("u_normal_matrix"), false, new Float32Array(normalMatrix(scene.model)));
  gl.uniform3fv(u("u_eye"), new Float32Array(scene.camera.eye));
  const m = scene.material;
  gl.uniform3fv(u("u_material_ambient"), new Float32Array(m.ambient));
  gl.uniform3fv(u("u_material_diffuse"), new Float32Array(m.diffuse));
  gl.uniform3fv(u("u_material_specular"), new Float32Array(m.specular));
  gl.uniform1f(u("u_material_shininess"), m.shininess);
  gl.uniform3fv(u("u_material_emission"), new Float32Array(m.emission));
  const lights = scene.lights;
  const block = gl.getUniformBlockIndex(prog, src.uniform("PPLights"));
  if (block !== gl.INVALID_INDEX) {
    setLightBlock(gl, prog, block, lights, src.uniform("u_light_type"));
  } else {
    gl.uniform1i(u("u_light_count"), lights.length);
    if (lights.length) {
      for (const key of ["position", "ambient", "diffuse", "specular", "attenuation"]) {
        gl.uniform3fv(u(`u_light_${key}`), lightArray(lights, key));
      }
      // PP_LIGHT_TYPES: each light's type, unit axis and cone (docs/shaders.md, Lighting options).
      const typed = lightTypeArrays(lights);
      gl.uniform1iv(u("u_light_type"), typed.type);
      gl.uniform3fv(u("u_light_direction"), typed.direction);
      gl.uniform3fv(u("u_light_spot"), typed.spot);
    }
  }
  // PP_OUTPUT: the exposure (the tone map and the encoding are compiled into the export).
  gl.uniform1f(u("u_exposure"), scene.output ? scene.output.exposure : 1.0);
  // PP_DIFFUSE_MAP: the map as the harness uploads it: SRGB8_ALPHA8 (decoded to linear before
  // filtering), LINEAR both ways, no mipmaps, REPEAT, on texture unit 0.
  const texels = diffuseTexels(scene);
  if (texels) {
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, gl.createTexture());
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.SRGB8_ALPHA8, texels.width, texels.height, 0, gl.RGBA, gl.UNSIGNED_BYTE,
                  texels.data);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.REPEAT);
    gl.uniform1i(u("u_diffuse_map"), 0);
  }

  const { fbo, float } = target(gl, width, height, q.target === "auto");
  gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
  gl.viewport(0, 0, width, height);
  gl.enable(gl.DEPTH_TEST);
  gl.depthFunc(gl.LESS);
  const bg = scene.background;
  const pixels = float ? new Float32Array(width * height * 4) : new Uint8Array(width * height * 4);

  // One frame: clear (alpha 0 = no surface), draw, read back. readPixels waits for the GPU.
  function frame() {
    gl.clearColor(bg[0], bg[1], bg[2], 0);
    gl.clearDepth(1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.drawElements(gl.TRIANGLES, scene.indices.length, gl.UNSIGNED_INT, 0);
    gl.readPixels(0, 0, width, height, gl.RGBA, float ? gl.FLOAT : gl.UNSIGNED_BYTE, pixels);
    return pixels;
  }
  frame();
  const glErr = gl.getError();
  if (glErr !== gl.NO_ERROR) throw new Error(`GL error 0x${glErr.toString(16)}`);

  // For bench/bench_webgl2.py: n frames, each drawn and read back; milliseconds per frame.
  window.bench = (n) => {
    const ms = [];
    for (let i = 0; i < n; ++i) { const t = performance.now(); frame(); ms.push(performance.now() - t); }
    return ms;
  };
  const dbg = gl.getExtension("WEBGL_debug_renderer_info");
  return {
    width, height, float,
    data: base64(flipRows(pixels, width, height)),
    view, projection,
    renderer: dbg ? gl.getParameter(dbg.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER),
    lightBlock: block !== gl.INVALID_INDEX,
  };
}

run(main);
