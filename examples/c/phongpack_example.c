/*
 * phongpack_example.c: draws one mesh with a phongpack shader pair, headless, into a float image.
 *
 * A small program to copy from: EGL with no window system, an OpenGL 3.3 core or OpenGL ES 3.0
 * context (the same source; build with -DPP_GLES for ES), the shader files of glsl/dist/330
 * (or glsl/dist/300es) as they ship, a minimal OBJ loader, the camera matrices computed here,
 * the lights as uniform arrays (or, built with -DPP_LIGHTS_UBO, as the std140 uniform block of
 * `phongpack export --lights ubo --max-lights 16`, filled from a C struct),
 * a float (RGBA32F) render target, and a PFM image out. Usage and the scene file's keys:
 * examples/c/README.md. The uniforms it sets are docs/shaders.md's interface table.
 *
 *     phongpack_example SCENE.txt OUT.pfm [--frames N]
 *
 * Exit status: 0 done; 2 bad input (the scene file, a file it names, the mesh, a shader that
 * does not compile or link), with one line naming what is wrong; 1 no usable EGL/GL here.
 */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, mkstemp, fchmod */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h> /* offsetof */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/stat.h> /* fchmod, umask */
#include <unistd.h>   /* close */

/* [docs:headers] */
#include <EGL/egl.h>
#include <EGL/eglext.h> /* eglGetPlatformDisplayEXT, EGL_PLATFORM_SURFACELESS_MESA */
#ifdef PP_GLES
#include <GLES3/gl3.h>
#else
#define GL_GLEXT_PROTOTYPES 1 /* GL 3.3 entry points straight from libGL (Mesa, NVIDIA) */
#include <GL/gl.h>
#include <GL/glext.h>
#endif
/* [/docs] */

#define MAX_SCENE_LIGHTS 16 /* the dist files' MAX_LIGHTS; a shader with fewer is checked below */
#define EXIT_BAD_INPUT 2
#define EXIT_NO_GL 1
#define PI 3.14159265358979323846

/* ------------------------------------------------------------------ errors */

/* Prints "phongpack_example: <message>" and exits with `status`. */
static void die(int status, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    fputs("phongpack_example: ", stderr);
    vfprintf(stderr, fmt, args);
    fputc('\n', stderr);
    va_end(args);
    exit(status);
}

/* The whole file as a NUL-terminated string (exit 2 when it cannot be read). */
static char *read_file(const char *path, const char *what) {
    FILE *f = fopen(path, "rb");
    if (!f) die(EXIT_BAD_INPUT, "%s: cannot open %s (%s)", what, path, strerror(errno));
    char *text = NULL;
    size_t size = 0, used = 0, got;
    do {
        if (used + 4096 + 1 > size) {
            size = 2 * size + 4096 + 1;
            text = realloc(text, size);
            if (!text) die(EXIT_BAD_INPUT, "%s: %s is too large to read", what, path);
        }
        got = fread(text + used, 1, size - used - 1, f);
        used += got;
    } while (got > 0);
    if (ferror(f)) die(EXIT_BAD_INPUT, "%s: cannot read %s", what, path);
    fclose(f);
    text[used] = '\0';
    return text;
}

/* ------------------------------------------------------------------ the scene file */

/* [docs:scene] */
typedef struct {
    float position[3], ambient[3], diffuse[3], specular[3], attenuation[3];
    int type;                   /* u_light_type: 0 point, 2 spot (a `spot` line after the light) */
    float direction[3], spot[3]; /* a spot's unit axis and (cos outer, cos inner, exponent) */
} Light;

typedef struct {
    char mesh[1024], vertex[1024], fragment[1024];
    char diffuse_map[1024]; /* a binary PPM (P6), sRGB; "" for none */
    int width, height;
    double background[3];
    double eye[3], target[3], up[3], fov_y, near, far;
    double model[4][4]; /* row-major, acting on column vectors: world = model * object */
    float ambient[3], diffuse[3], specular[3], shininess, emission[3];
    float exposure;   /* u_exposure: the output stage's factor (default 1) */
    Light lights[MAX_SCENE_LIGHTS];
    int light_lines;  /* `light` lines given: uploaded into slots 0 .. light_lines - 1 */
    int light_count;  /* u_light_count: lights in use (default light_lines) */
} Scene;
/* [/docs] */

/* Reads exactly n numbers from `text` into out (double); 0 when there are more or fewer, or, with
 * `finite`, when one is NaN or infinite (strtod takes "nan" and "inf"; the harness does not). */
static int numbers(const char *text, double *out, int n, int finite) {
    char *end;
    for (int i = 0; i < n; i++) {
        out[i] = strtod(text, &end);
        if (end == text || (finite && !isfinite(out[i]))) return 0;
        text = end;
    }
    while (*text == ' ' || *text == '\t') text++;
    return *text == '\0';
}

/* 1 when all n values are finite. */
static int all_finite(const double *v, int n) {
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* 1 when all n values are >= 0 (NaN is not). */
static int non_negative(const double *v, int n) {
    for (int i = 0; i < n; i++)
        if (!(v[i] >= 0)) return 0;
    return 1;
}

/* 1 when v is an integer in [low, high]: checked while still a double, since a cast of a value
 * outside int's range is undefined (1e20 or 2^32 + 1 must not become some int). */
static int integer_in(double v, double low, double high) {
    return v >= low && v <= high && v == floor(v);
}

/* `text` without the spaces, tabs and carriage returns at either end (cut in place). */
static char *trim(char *text) {
    while (*text == ' ' || *text == '\t' || *text == '\r') text++;
    size_t len = strlen(text);
    while (len && (text[len - 1] == ' ' || text[len - 1] == '\t' || text[len - 1] == '\r')) text[--len] = '\0';
    return text;
}

static void cross3(const double a[3], const double b[3], double out[3]); /* with the matrices below */

static double length3(const double v[3]) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

/* 1 when the model matrix is affine: last row 0 0 0 1, to numpy.allclose's tolerance (the harness's). */
static int model_affine(const double m[4][4]) {
    for (int c = 0; c < 4; c++)
        if (!(fabs(m[3][c] - (c == 3)) <= 1e-8 + 1e-5 * (c == 3))) return 0;
    return 1;
}

/* 1 when the upper 3x3 is invertible well enough for the normal matrix. The harness refuses a 2-norm
 * condition number over 1e12; the Frobenius one, ||A|| ||A^-1|| (A^-1 = transpose(cofactors) / det),
 * is 1 to 3 times that, so refusing it over 3e12 refuses no matrix the harness takes. */
static int model_invertible(const double m[4][4]) {
    double cof[3][3], a2 = 0, cof2 = 0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            int r1 = (r + 1) % 3, r2 = (r + 2) % 3, c1 = (c + 1) % 3, c2 = (c + 2) % 3;
            cof[r][c] = m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1];
            a2 += m[r][c] * m[r][c];
            cof2 += cof[r][c] * cof[r][c];
        }
    double det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
    return det != 0.0 && sqrt(a2) * sqrt(cof2) <= 3e12 * fabs(det);
}

/* `key = value` lines; '#' starts a comment. Every key is in examples/c/README.md. The key is the
 * whole text before '=' (trimmed): `Size`, `size2` or `mesh foo` is no key, and is refused. */
static void load_scene(const char *path, Scene *s) {
    char *text = read_file(path, "scene");
    memset(s, 0, sizeof *s);
    s->width = s->height = 64;
    double defaults[] = {0, 0.5, 3, 0, 0, 0, 0, 1, 0};
    memcpy(s->eye, defaults, 3 * sizeof(double));
    memcpy(s->target, defaults + 3, 3 * sizeof(double));
    memcpy(s->up, defaults + 6, 3 * sizeof(double));
    s->fov_y = 45.0, s->near = 0.01, s->far = 100.0;
    for (int i = 0; i < 4; i++) s->model[i][i] = 1.0;
    for (int i = 0; i < 3; i++)
        s->ambient[i] = 0.1f, s->diffuse[i] = 0.7f, s->specular[i] = 0.5f;
    s->shininess = 32.0f;
    s->exposure = 1.0f;
    s->light_count = -1;
    /* `light` lines as read, checked once light_count is known: a slot past it is never read by
     * the shaders, so it may hold anything (NaN included), which is how a test fills one. */
    double light_values[MAX_SCENE_LIGHTS][15];
    int light_line_no[MAX_SCENE_LIGHTS];

    int line_no = 0;
    for (char *line = text, *end; line && *line; line = end) {
        end = strchr(line, '\n');
        if (end) *end++ = '\0';
        line_no++;
        char *hash = strchr(line, '#');
        if (hash) *hash = '\0';
        line = trim(line);
        if (!*line) continue;  /* blank or comment */
        char *eq = strchr(line, '=');
        if (!eq) die(EXIT_BAD_INPUT, "%s: line %d: expected key = value; got '%s'", path, line_no, line);
        *eq = '\0';
        char *key = trim(line), *value = trim(eq + 1);
        size_t len = strlen(value);
        double v[16];
        char *strings[] = {s->mesh, s->vertex, s->fragment, s->diffuse_map};
        const char *string_keys[] = {"mesh", "vertex", "fragment", "diffuse_map"};
        double *vec3s[] = {s->background, s->eye, s->target, s->up};
        const char *vec3_keys[] = {"background", "eye", "target", "up"};
        float *mat3s[] = {s->ambient, s->diffuse, s->specular, s->emission};
        const char *mat_keys[] = {"ambient", "diffuse", "specular", "emission"};
        int done = 0;
        for (int i = 0; i < 4 && !done; i++)
            if (!strcmp(key, string_keys[i])) {
                if (!len || len >= sizeof s->mesh) die(EXIT_BAD_INPUT, "%s: %s: expected a path", path, key);
                strcpy(strings[i], value), done = 1;
            }
        for (int i = 0; i < 4 && !done; i++)
            if (!strcmp(key, vec3_keys[i])) {
                if (!numbers(value, vec3s[i], 3, 1))
                    die(EXIT_BAD_INPUT, "%s: %s: expected 3 finite numbers; got '%s'", path, key, value);
                done = 1;
            }
        for (int i = 0; i < 4 && !done; i++)
            if (!strcmp(key, mat_keys[i])) {
                if (!numbers(value, v, 3, 1) || !non_negative(v, 3))
                    die(EXIT_BAD_INPUT, "%s: %s: expected 3 finite numbers >= 0; got '%s'", path, key, value);
                for (int k = 0; k < 3; k++) mat3s[i][k] = (float)v[k];
                done = 1;
            }
        if (done) continue;
        if (!strcmp(key, "size")) {
            /* The upper bound is the GL's (GL_MAX_RENDERBUFFER_SIZE), checked once a context exists. */
            if (!numbers(value, v, 2, 1) || !integer_in(v[0], 1, INT_MAX) || !integer_in(v[1], 1, INT_MAX))
                die(EXIT_BAD_INPUT, "%s: size: expected WIDTH HEIGHT, integers >= 1; got '%s'", path, value);
            s->width = (int)v[0], s->height = (int)v[1];
        } else if (!strcmp(key, "fov_y") || !strcmp(key, "near") || !strcmp(key, "far")) {
            if (!numbers(value, v, 1, 1)) die(EXIT_BAD_INPUT, "%s: %s: expected a finite number; got '%s'", path, key, value);
            if (!strcmp(key, "fov_y")) s->fov_y = v[0];
            else if (!strcmp(key, "near")) s->near = v[0];
            else s->far = v[0];
        } else if (!strcmp(key, "shininess")) {
            if (!numbers(value, v, 1, 1) || !non_negative(v, 1))
                die(EXIT_BAD_INPUT, "%s: shininess: expected a finite number >= 0; got '%s'", path, value);
            s->shininess = (float)v[0];
        } else if (!strcmp(key, "model")) {
            if (!numbers(value, v, 16, 1))
                die(EXIT_BAD_INPUT, "%s: model: expected 16 finite numbers, row by row; got '%s'", path, value);
            for (int i = 0; i < 16; i++) s->model[i / 4][i % 4] = v[i];
        } else if (!strcmp(key, "light")) {
            if (s->light_lines == MAX_SCENE_LIGHTS)
                die(EXIT_BAD_INPUT, "%s: light: expected at most %d light lines", path, MAX_SCENE_LIGHTS);
            if (!numbers(value, v, 15, 0))
                die(EXIT_BAD_INPUT, "%s: light: expected 15 numbers (position, ambient, diffuse, specular, "
                    "attenuation: 3 each); got '%s'", path, value);
            memcpy(light_values[s->light_lines], v, 15 * sizeof(double));
            light_line_no[s->light_lines] = line_no;
            Light *l = &s->lights[s->light_lines++];
            float *fields[5] = {l->position, l->ambient, l->diffuse, l->specular, l->attenuation};
            for (int i = 0; i < 15; i++) fields[i / 3][i % 3] = (float)v[i];
        } else if (!strcmp(key, "spot")) {
            /* The light line just before becomes a spot: its unit axis and its cone, as the
             * harness uploads them (docs/shaders.md, Lighting options). */
            if (s->light_lines == 0 || s->lights[s->light_lines - 1].type != 0)
                die(EXIT_BAD_INPUT, "%s: line %d: spot: expected right after a light line (one spot line each)", path,
                    line_no);
            if (!numbers(value, v, 6, 1) || fabs(length3(v) - 1.0) > 1e-6 || !(v[3] >= 0 && v[3] <= v[4] && v[4] <= 1)
                || !(v[5] >= 0 && v[5] <= 128))
                die(EXIT_BAD_INPUT, "%s: spot: expected 6 numbers: a unit direction (3), cos outer <= cos inner in "
                    "[0, 1], an exponent from 0 to 128; got '%s'", path, value);
            Light *l = &s->lights[s->light_lines - 1];
            l->type = 2;
            for (int i = 0; i < 3; i++) l->direction[i] = (float)v[i], l->spot[i] = (float)v[3 + i];
        } else if (!strcmp(key, "exposure")) {
            if (!numbers(value, v, 1, 1) || !(v[0] > 0 && v[0] <= 65504))
                die(EXIT_BAD_INPUT, "%s: exposure: expected a finite number > 0 and <= 65504; got '%s'", path, value);
            s->exposure = (float)v[0];
        } else if (!strcmp(key, "light_count")) {
            if (!numbers(value, v, 1, 1) || !integer_in(v[0], 0, MAX_SCENE_LIGHTS))
                die(EXIT_BAD_INPUT, "%s: light_count: expected an integer from 0 to %d; got '%s'", path,
                    MAX_SCENE_LIGHTS, value);
            s->light_count = (int)v[0];
        } else {
            die(EXIT_BAD_INPUT, "%s: line %d: unknown key '%s' (see examples/c/README.md)", path, line_no, key);
        }
    }
    free(text);
    /* What the harness refuses in a scene, refused here too (docs/harness.md, Scene files). */
    if (!s->mesh[0] || !s->vertex[0] || !s->fragment[0])
        die(EXIT_BAD_INPUT, "%s: mesh, vertex and fragment: expected a path each", path);
    double forward[3] = {s->target[0] - s->eye[0], s->target[1] - s->eye[1], s->target[2] - s->eye[2]}, side[3];
    if (!(length3(forward) >= 1e-9))
        die(EXIT_BAD_INPUT, "%s: target: expected a point other than eye (%g %g %g)", path, s->eye[0], s->eye[1], s->eye[2]);
    cross3(forward, s->up, side);
    if (!(length3(side) >= 1e-9 * length3(forward) * fmax(length3(s->up), 1e-300)))
        die(EXIT_BAD_INPUT, "%s: up: expected a direction not parallel to target - eye; got %g %g %g", path,
            s->up[0], s->up[1], s->up[2]);
    if (!(s->fov_y > 0 && s->fov_y < 180)) die(EXIT_BAD_INPUT, "%s: fov_y: expected degrees in (0, 180)", path);
    if (!(s->near > 0 && s->far > s->near)) die(EXIT_BAD_INPUT, "%s: near, far: expected 0 < near < far", path);
    if (!model_affine(s->model))
        die(EXIT_BAD_INPUT, "%s: model: expected an affine matrix (last row 0 0 0 1)", path);
    if (!model_invertible(s->model))
        die(EXIT_BAD_INPUT, "%s: model: expected an invertible upper 3x3 (normals need its inverse)", path);
    if (s->light_count < 0) s->light_count = s->light_lines;
    if (s->light_count > s->light_lines)
        die(EXIT_BAD_INPUT, "%s: light_count: expected at most the %d light lines given; got %d", path,
            s->light_lines, s->light_count);
    for (int i = 0; i < s->light_count; i++) {
        const double *l = light_values[i];
        if (!all_finite(l, 15))
            die(EXIT_BAD_INPUT, "%s: line %d: light: expected 15 finite numbers (a light in use)", path, light_line_no[i]);
        if (!non_negative(l + 3, 12) || !(l[12] > 0 || l[13] > 0 || l[14] > 0))
            die(EXIT_BAD_INPUT, "%s: line %d: light: expected ambient, diffuse, specular >= 0 and attenuation "
                ">= 0, not all zero", path, light_line_no[i]);
    }
}

/* ------------------------------------------------------------------ the mesh */

typedef struct {
    float *positions, *normals; /* 3 floats per vertex each */
    float *texcoords;           /* 2 per vertex: the corners' vt (0 0 for a v//vn corner) */
    unsigned *indices;          /* 3 per triangle */
    int vertex_count, index_count;
    int has_texcoords;          /* 1 when some corner names a vt */
} Mesh;

/* Makes room for element `count` (0-based) of an array of `item`-byte elements (capacity doubles). */
static void *grow(void *array, int count, int *capacity, size_t item) {
    if (count < *capacity) return array;
    *capacity = *capacity ? 2 * *capacity : 256;
    array = realloc(array, (size_t)*capacity * item);
    if (!array) die(EXIT_BAD_INPUT, "mesh: out of memory");
    return array;
}

/* One file index (1-based, or negative: counted from the end) as 0-based; -1 when out of range. */
static int obj_index(long i, int count) {
    long k = i > 0 ? i - 1 : count + i;
    return (i != 0 && k >= 0 && k < count) ? (int)k : -1;
}

/*
 * A minimal OBJ reader: `v x y z`, `vt u v`, `vn x y z` and `f` lines whose corners are v//vn or
 * v/vt/vn (every corner needs a normal); other lines are ignored. A corner whose position,
 * texture coordinate and normal indices are those of an earlier one reuses that vertex. Triangles are kept as they are; a quad a b c d
 * becomes a b c and c d a (as trimesh splits it, so the harness draws the same triangles), a
 * larger polygon a fan around its first corner.
 */
static Mesh load_obj(const char *path) {
    char *text = read_file(path, "mesh");
    float *v = NULL, *vn = NULL, *vt = NULL;
    int nv = 0, cap_v = 0, nvn = 0, cap_vn = 0, nvt = 0, cap_vt = 0;
    Mesh m = {0};
    int cap_p = 0, cap_n = 0, cap_t = 0, cap_i = 0;
    int *first = NULL, *next = NULL, *normal_of = NULL, *texcoord_of = NULL; /* lookup: per position, a chain */
    int cap_first = 0, cap_next = 0, cap_normal = 0, cap_texcoord = 0;
    int line_no = 0;
    for (char *line = text, *end; line && *line; line = end) {
        end = strchr(line, '\n');
        if (end) *end++ = '\0';
        line_no++;
        if (line[0] == 'v' && line[1] == 't' && line[2] == ' ') {
            double d[2]; /* u v (a third, w, is ignored) */
            if (sscanf(line + 3, "%lf %lf", &d[0], &d[1]) != 2 || !isfinite(d[0]) || !isfinite(d[1]))
                die(EXIT_BAD_INPUT, "mesh: %s: line %d: expected 2 finite numbers", path, line_no);
            float uv[2] = {(float)d[0], (float)d[1]};
            vt = grow(vt, nvt, &cap_vt, sizeof uv);
            memcpy(vt + 2 * nvt++, uv, sizeof uv);
        } else if (line[0] == 'v' && (line[1] == ' ' || (line[1] == 'n' && line[2] == ' '))) {
            int normal = line[1] == 'n';
            double d[3]; /* read as double, then rounded to float: as the harness (float64) uploads */
            if (sscanf(line + 2 + normal, "%lf %lf %lf", &d[0], &d[1], &d[2]) != 3 ||
                !isfinite(d[0]) || !isfinite(d[1]) || !isfinite(d[2]))
                die(EXIT_BAD_INPUT, "mesh: %s: line %d: expected 3 finite numbers", path, line_no);
            float xyz[3] = {(float)d[0], (float)d[1], (float)d[2]};
            if (normal) {
                vn = grow(vn, nvn, &cap_vn, sizeof xyz);
                memcpy(vn + 3 * nvn++, xyz, sizeof xyz);
            } else {
                v = grow(v, nv, &cap_v, sizeof xyz);
                memcpy(v + 3 * nv++, xyz, sizeof xyz);
                first = grow(first, nv - 1, &cap_first, sizeof(int));
                first[nv - 1] = -1;
            }
        } else if (line[0] == 'f' && line[1] == ' ') {
            int corner[64], n = 0;
            for (char *tok = strtok(line + 2, " \t\r"); tok; tok = strtok(NULL, " \t\r")) {
                long pi = 0, ti = 0, ni = 0;
                if (n == 64) die(EXIT_BAD_INPUT, "mesh: %s: line %d: more than 64 corners", path, line_no);
                if (sscanf(tok, "%ld//%ld", &pi, &ni) != 2 && sscanf(tok, "%ld/%ld/%ld", &pi, &ti, &ni) != 3)
                    die(EXIT_BAD_INPUT, "mesh: %s: line %d: face corner '%s': expected v//vn or v/vt/vn "
                        "(this loader needs the file's normals)", path, line_no, tok);
                int p = obj_index(pi, nv), q = obj_index(ni, nvn), t = ti ? obj_index(ti, nvt) : -1;
                if (p < 0 || q < 0 || (ti && t < 0))
                    die(EXIT_BAD_INPUT, "mesh: %s: line %d: face corner '%s' names a vertex, texture coordinate or "
                        "normal that is not there (%d v, %d vt, %d vn so far)", path, line_no, tok, nv, nvt, nvn);
                int k = first[p];
                while (k >= 0 && (normal_of[k] != q || texcoord_of[k] != t)) k = next[k];
                if (k < 0) { /* a new (position, texcoord, normal): a new GL vertex */
                    k = m.vertex_count++;
                    m.positions = grow(m.positions, k, &cap_p, 3 * sizeof(float));
                    m.normals = grow(m.normals, k, &cap_n, 3 * sizeof(float));
                    m.texcoords = grow(m.texcoords, k, &cap_t, 2 * sizeof(float));
                    next = grow(next, k, &cap_next, sizeof(int));
                    normal_of = grow(normal_of, k, &cap_normal, sizeof(int));
                    texcoord_of = grow(texcoord_of, k, &cap_texcoord, sizeof(int));
                    memcpy(m.positions + 3 * k, v + 3 * p, 3 * sizeof(float));
                    memcpy(m.normals + 3 * k, vn + 3 * q, 3 * sizeof(float));
                    m.texcoords[2 * k] = t >= 0 ? vt[2 * t] : 0.0f;
                    m.texcoords[2 * k + 1] = t >= 0 ? vt[2 * t + 1] : 0.0f;
                    m.has_texcoords |= t >= 0;
                    normal_of[k] = q, texcoord_of[k] = t, next[k] = first[p], first[p] = k;
                }
                corner[n++] = k;
            }
            if (n < 3) die(EXIT_BAD_INPUT, "mesh: %s: line %d: a face needs 3 corners or more", path, line_no);
            int quad[6] = {corner[0], corner[1], corner[2], corner[2], corner[3], corner[0]};
            for (int t = 0; t < n - 2; t++) {
                m.indices = grow(m.indices, m.index_count / 3, &cap_i, 3 * sizeof(unsigned));
                for (int c = 0; c < 3; c++) {
                    int fan[3] = {corner[0], corner[t + 1], corner[t + 2]};
                    m.indices[m.index_count++] = (unsigned)(n == 4 ? quad[3 * t + c] : fan[c]);
                }
            }
        }
    }
    if (m.index_count == 0) die(EXIT_BAD_INPUT, "mesh: %s: no faces (expected f lines)", path);
    free(text), free(v), free(vn), free(vt), free(first), free(next), free(normal_of), free(texcoord_of);
    return m;
}

/* ------------------------------------------------------------------ matrices */

/* [docs:matrices] */
/* All matrices here are double, row-major, acting on column vectors (clip = P V M p), as the
 * formulas are written; upload() turns them into the column-major floats GL expects. */
typedef double Mat4[4][4];

static void normalize3(double v[3]) {
    double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    v[0] /= len, v[1] /= len, v[2] /= len;
}

static void cross3(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* View matrix: right-handed, the camera at `eye` looking down its -z towards `target`.
 * f = normalize(target - eye), s = normalize(f x up), u = s x f; rows s, u, -f; then -R eye. */
static void look_at(const double eye[3], const double target[3], const double up[3], Mat4 view) {
    double f[3] = {target[0] - eye[0], target[1] - eye[1], target[2] - eye[2]}, s[3], u[3];
    normalize3(f);
    cross3(f, up, s);
    normalize3(s);
    cross3(s, f, u);
    memset(view, 0, sizeof(Mat4));
    for (int c = 0; c < 3; c++) view[0][c] = s[c], view[1][c] = u[c], view[2][c] = -f[c];
    for (int r = 0; r < 3; r++) view[r][3] = -(view[r][0] * eye[0] + view[r][1] * eye[1] + view[r][2] * eye[2]);
    view[3][3] = 1.0;
}

/* OpenGL perspective (gluPerspective): vertical fov in degrees, aspect = width / height,
 * near and far > 0; eye-space z in [-near, -far] maps to NDC z in [-1, 1]. */
static void perspective(double fov_y_deg, double aspect, double near, double far, Mat4 proj) {
    double f = 1.0 / tan(fov_y_deg * (PI / 180.0) / 2.0);
    memset(proj, 0, sizeof(Mat4));
    proj[0][0] = f / aspect;
    proj[1][1] = f;
    proj[2][2] = (far + near) / (near - far);
    proj[2][3] = 2.0 * far * near / (near - far);
    proj[3][2] = -1.0;
}

/* Normal matrix: the inverse transpose of the model matrix's upper 3x3 (cofactors / determinant),
 * so normals stay perpendicular to surfaces under non-uniform scale. */
static int normal_matrix(const Mat4 m, double out[3][3]) {
    double cof[3][3];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            int r1 = (r + 1) % 3, r2 = (r + 2) % 3, c1 = (c + 1) % 3, c2 = (c + 2) % 3;
            cof[r][c] = m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1];
        }
    double det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
    if (det == 0.0) return 0;
    /* inverse = transpose(cof) / det, so its transpose is cof / det. */
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) out[r][c] = cof[r][c] / det;
    return 1;
}

/* Column-major float copy of a row-major n x n double matrix: out[c * n + r] = m[r][c]. */
static void upload(const double *m, int n, float *out) {
    for (int r = 0; r < n; r++)
        for (int c = 0; c < n; c++) out[c * n + r] = (float)m[r * n + c];
}
/* [/docs] */

/* ------------------------------------------------------------------ EGL and GL */

/* [docs:context] */
/* A GL context with no window: the surfaceless platform (Mesa) when offered, else the default
 * display; no EGL surface at all (we draw into our own framebuffer). */
static void create_context(void) {
    EGLDisplay display = EGL_NO_DISPLAY;
    const char *client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_platform_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)eglGetProcAddress("eglGetPlatformDisplayEXT");
    if (client && strstr(client, "EGL_MESA_platform_surfaceless") && get_platform_display)
        display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, NULL);
    if (display == EGL_NO_DISPLAY) display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
    EGLint major, minor;
    if (display == EGL_NO_DISPLAY || !eglInitialize(display, &major, &minor))
        die(EXIT_NO_GL, "EGL: no display (eglInitialize failed, error 0x%04x)", eglGetError());
#ifdef PP_GLES
    EGLenum api = EGL_OPENGL_ES_API;
    EGLint renderable = EGL_OPENGL_ES3_BIT;
    const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0, EGL_NONE};
#else
    EGLenum api = EGL_OPENGL_API;
    EGLint renderable = EGL_OPENGL_BIT;
    const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                      EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                      EGL_NONE};
#endif
    const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, renderable, EGL_SURFACE_TYPE, 0, EGL_NONE};
    EGLConfig config;
    EGLint configs = 0;
    if (!eglBindAPI(api) || !eglChooseConfig(display, config_attribs, &config, 1, &configs) || configs < 1)
        die(EXIT_NO_GL, "EGL %d.%d: no config for this API (error 0x%04x)", major, minor, eglGetError());
    EGLContext context = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attribs);
    if (context == EGL_NO_CONTEXT || !eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
        die(EXIT_NO_GL, "EGL: cannot create or bind the context (error 0x%04x)", eglGetError());
}
/* [/docs] */

/* The GLSL this build compiles: the dist folder's #version line. A file for the other API
 * would fail only at link time on Mesa ("lacks main"); say which folder to take instead. */
static void check_version(const char *path, const char *what) {
#ifdef PP_GLES
    const char *wanted = "#version 300 es", *folder = "glsl/dist/300es";
#else
    const char *wanted = "#version 330", *folder = "glsl/dist/330";
#endif
    char *text = read_file(path, what);
    const char *line = text;
    while (*line == ' ' || *line == '\t' || *line == '\n' || *line == '\r') line++;
    int ok = strncmp(line, wanted, strlen(wanted)) == 0;
    free(text);
    if (!ok) die(EXIT_BAD_INPUT, "%s: %s: expected a file opening with %s (%s) for this build", what, path, wanted, folder);
}

/* [docs:compile] */
/* Compiles one stage; on failure prints the driver's log, names the file, and exits 2. */
static GLuint compile(GLenum stage, const char *path) {
    char *source = read_file(path, stage == GL_VERTEX_SHADER ? "vertex" : "fragment");
    GLuint shader = glCreateShader(stage);
    glShaderSource(shader, 1, (const GLchar *const *)&source, NULL);
    glCompileShader(shader);
    free(source);
    GLint ok = 0;
    glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[4096] = "";
        glGetShaderInfoLog(shader, sizeof log, NULL, log);
        fprintf(stderr, "%s", log);
        die(EXIT_BAD_INPUT, "%s: does not compile (the log above)", path);
    }
    return shader;
}

static GLuint link_program(const char *vertex_path, const char *fragment_path) {
    GLuint program = glCreateProgram();
    glAttachShader(program, compile(GL_VERTEX_SHADER, vertex_path));
    glAttachShader(program, compile(GL_FRAGMENT_SHADER, fragment_path));
    glLinkProgram(program);
    GLint ok = 0;
    glGetProgramiv(program, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[4096] = "";
        glGetProgramInfoLog(program, sizeof log, NULL, log);
        fprintf(stderr, "%s", log);
        die(EXIT_BAD_INPUT, "%s + %s: do not link (the log above)", vertex_path, fragment_path);
    }
    return program;
}
/* [/docs] */

/* Length of the program's u_light_position array (its MAX_LIGHTS); 0 when it has none. */
static int light_capacity(GLuint program) {
    GLint count = 0, size;
    GLenum type;
    char name[64];
    glGetProgramiv(program, GL_ACTIVE_UNIFORMS, &count);
    for (GLint i = 0; i < count; i++) {
        glGetActiveUniform(program, (GLuint)i, sizeof name, NULL, &size, &type, name);
        if (!strcmp(name, "u_light_position[0]") || !strcmp(name, "u_light_position")) return size;
    }
    return 0;
}

/* [docs:target] */
/* The float render target: an RGBA32F colour renderbuffer (unclamped values) and a depth one.
 * OpenGL ES 3.0 can render into RGBA32F only with EXT_color_buffer_float (WebGL2 likewise). */
static void create_target(int width, int height) {
#ifdef PP_GLES
    int float_ok = 0;
    GLint extensions = 0;
    glGetIntegerv(GL_NUM_EXTENSIONS, &extensions);
    for (GLint i = 0; i < extensions; i++)
        float_ok |= !strcmp((const char *)glGetStringi(GL_EXTENSIONS, (GLuint)i), "GL_EXT_color_buffer_float");
    if (!float_ok)
        die(EXIT_NO_GL, "GLES: no GL_EXT_color_buffer_float, so no RGBA32F target (use RGBA8: clamped values)");
#endif
    GLuint fbo, color, depth;
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glGenRenderbuffers(1, &color);
    glBindRenderbuffer(GL_RENDERBUFFER, color);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA32F, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color);
    glGenRenderbuffers(1, &depth);
    glBindRenderbuffer(GL_RENDERBUFFER, depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        die(EXIT_NO_GL, "GL: the RGBA32F + depth framebuffer is incomplete at %dx%d", width, height);
    glViewport(0, 0, width, height);
}
/* [/docs] */

/* [docs:buffers] */
/* A core context draws nothing without a vertex array object; the index buffer is part of it. */
static GLuint upload_mesh(const Mesh *m) {
    GLuint vao, buffers[4];
    glGenVertexArrays(1, &vao);
    glBindVertexArray(vao);
    glGenBuffers(4, buffers);
    /* a_position: location 0, a_normal: location 1 (vec3 each, as the shaders declare). */
    glBindBuffer(GL_ARRAY_BUFFER, buffers[0]);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)m->vertex_count * 3 * sizeof(float), m->positions, GL_STATIC_DRAW);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, 0);
    glEnableVertexAttribArray(0);
    glBindBuffer(GL_ARRAY_BUFFER, buffers[1]);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)m->vertex_count * 3 * sizeof(float), m->normals, GL_STATIC_DRAW);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 0, 0);
    glEnableVertexAttribArray(1);
    if (m->has_texcoords) { /* a_texcoord: location 2, vec2 (read with a map option on) */
        glBindBuffer(GL_ARRAY_BUFFER, buffers[3]);
        glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)m->vertex_count * 2 * sizeof(float), m->texcoords, GL_STATIC_DRAW);
        glVertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, 0, 0);
        glEnableVertexAttribArray(2);
    }
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, buffers[2]);  /* recorded in the bound VAO */
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, (GLsizeiptr)m->index_count * sizeof(unsigned), m->indices, GL_STATIC_DRAW);
    return vao;
}
/* [/docs] */

#ifdef PP_LIGHTS_UBO
/* [docs:lightblock] */
/* The uniform block PPLights of `phongpack export --lights ubo` (docs/shaders.md, "The light
 * block"), as std140 lays it out: the count in the first 4 bytes of 16, then each array with
 * every element padded to four 4-byte words. N = MAX_SCENE_LIGHTS must be the export's
 * --max-lights. An export with --option light-types has the whole struct; one without ends
 * before `type` (the light-type arrays come last), so the first offsetof(PPLights, type) bytes
 * are its block: GL_UNIFORM_BLOCK_DATA_SIZE says which (checked below). */
typedef struct {
    GLint count;                              /* u_light_count, offset 0 */
    GLint pad[3];                             /* std140: the arrays start on a 16-byte boundary */
    GLfloat position[MAX_SCENE_LIGHTS][4];    /* offset 16; x y z, the 4th float padding */
    GLfloat ambient[MAX_SCENE_LIGHTS][4];     /* offset 16 + 16 N */
    GLfloat diffuse[MAX_SCENE_LIGHTS][4];     /* offset 16 + 32 N */
    GLfloat specular[MAX_SCENE_LIGHTS][4];    /* offset 16 + 48 N */
    GLfloat attenuation[MAX_SCENE_LIGHTS][4]; /* offset 16 + 64 N; without light types 16 + 80 N bytes */
    GLint type[MAX_SCENE_LIGHTS][4];          /* offset 16 + 80 N; the code in element 0 */
    GLfloat direction[MAX_SCENE_LIGHTS][4];   /* offset 16 + 96 N */
    GLfloat spot[MAX_SCENE_LIGHTS][4];        /* offset 16 + 112 N; 16 + 128 N bytes in all */
} PPLights;

/* Fills PPLights from the scene and binds it at binding point 0: GLSL 3.30 and ES 3.00 have no
 * layout(binding = ...), so the program's block is pointed there with glUniformBlockBinding. */
static void set_light_block(GLuint prog, const Scene *s) {
    GLuint index = glGetUniformBlockIndex(prog, "PPLights");
    if (index == GL_INVALID_INDEX)
        die(EXIT_BAD_INPUT, "%s: no uniform block PPLights; this build takes an export made with "
            "phongpack export --lights ubo", s->fragment);
    /* Whether the block holds the light-type arrays: asked of the GL by name, since the size alone
     * cannot tell (with types, 10 lights take the bytes 16 lights take without). */
    const GLchar *type_name = "u_light_type[0]";
    GLuint type_index = GL_INVALID_INDEX;
    glGetUniformIndices(prog, 1, &type_name, &type_index);
    int typed = type_index != GL_INVALID_INDEX;
    GLint size = 0, want = typed ? (GLint)sizeof(PPLights) : (GLint)offsetof(PPLights, type);
    glGetActiveUniformBlockiv(prog, index, GL_UNIFORM_BLOCK_DATA_SIZE, &size);
    if (size != want)
        die(EXIT_BAD_INPUT, "%s: uniform block PPLights is %d bytes; expected %d%s (an export made with "
            "--max-lights %d)", s->fragment, size, (int)want, typed ? " with light types" : "", MAX_SCENE_LIGHTS);
    PPLights block;
    memset(&block, 0, sizeof block); /* the padding and the slots past light_lines read as zero */
    block.count = s->light_count;
    for (int i = 0; i < s->light_lines; i++) {
        const Light *l = &s->lights[i];
        memcpy(block.position[i], l->position, 3 * sizeof(float));
        memcpy(block.ambient[i], l->ambient, 3 * sizeof(float));
        memcpy(block.diffuse[i], l->diffuse, 3 * sizeof(float));
        memcpy(block.specular[i], l->specular, 3 * sizeof(float));
        memcpy(block.attenuation[i], l->attenuation, 3 * sizeof(float));
        block.type[i][0] = l->type;
        memcpy(block.direction[i], l->direction, 3 * sizeof(float));
        memcpy(block.spot[i], l->spot, 3 * sizeof(float));
    }
    GLuint ubo;
    glGenBuffers(1, &ubo);
    glBindBuffer(GL_UNIFORM_BUFFER, ubo);
    glBufferData(GL_UNIFORM_BUFFER, size, &block, GL_STATIC_DRAW); /* the block's bytes: all, or up to type */
    glUniformBlockBinding(prog, index, 0);
    glBindBufferBase(GL_UNIFORM_BUFFER, 0, ubo);
}
/* [/docs] */
#endif

/* [docs:uniforms] */
/* Every uniform of docs/shaders.md's interface, from the scene. Light slots from light_lines
 * on keep GL's initial zeros; the shaders read only the first u_light_count. */
static void set_uniforms(GLuint prog, const Scene *s) {
    Mat4 view, projection;
    double normal[3][3];
    float m4[16], m3[9];
    look_at(s->eye, s->target, s->up, view);
    perspective(s->fov_y, (double)s->width / s->height, s->near, s->far, projection);
    if (!normal_matrix(s->model, normal)) die(EXIT_BAD_INPUT, "model: expected an invertible matrix");

    glUseProgram(prog);
    /* Column-major data, so transpose = GL_FALSE (GLES requires GL_FALSE anyway). */
    upload(&s->model[0][0], 4, m4);
    glUniformMatrix4fv(glGetUniformLocation(prog, "u_model"), 1, GL_FALSE, m4);
    upload(&view[0][0], 4, m4);
    glUniformMatrix4fv(glGetUniformLocation(prog, "u_view"), 1, GL_FALSE, m4);
    upload(&projection[0][0], 4, m4);
    glUniformMatrix4fv(glGetUniformLocation(prog, "u_projection"), 1, GL_FALSE, m4);
    upload(&normal[0][0], 3, m3);
    glUniformMatrix3fv(glGetUniformLocation(prog, "u_normal_matrix"), 1, GL_FALSE, m3);
    /* u_eye must be the eye u_view was built from: the view vector of the highlight uses it. */
    glUniform3f(glGetUniformLocation(prog, "u_eye"), (float)s->eye[0], (float)s->eye[1], (float)s->eye[2]);

    glUniform3fv(glGetUniformLocation(prog, "u_material_ambient"), 1, s->ambient);
    glUniform3fv(glGetUniformLocation(prog, "u_material_diffuse"), 1, s->diffuse);
    glUniform3fv(glGetUniformLocation(prog, "u_material_specular"), 1, s->specular);
    glUniform1f(glGetUniformLocation(prog, "u_material_shininess"), s->shininess);
    glUniform3fv(glGetUniformLocation(prog, "u_material_emission"), 1, s->emission);

#ifdef PP_LIGHTS_UBO
    set_light_block(prog, s); /* the lights: one buffer for the block (above) */
#else
    /* Lights: five vec3 arrays of MAX_LIGHTS entries; n = light_lines entries set here. */
    float position[MAX_SCENE_LIGHTS * 3], ambient[MAX_SCENE_LIGHTS * 3], diffuse[MAX_SCENE_LIGHTS * 3];
    float specular[MAX_SCENE_LIGHTS * 3], attenuation[MAX_SCENE_LIGHTS * 3];
    int n = s->light_lines;
    for (int i = 0; i < n; i++) {
        memcpy(position + 3 * i, s->lights[i].position, 3 * sizeof(float));
        memcpy(ambient + 3 * i, s->lights[i].ambient, 3 * sizeof(float));
        memcpy(diffuse + 3 * i, s->lights[i].diffuse, 3 * sizeof(float));
        memcpy(specular + 3 * i, s->lights[i].specular, 3 * sizeof(float));
        memcpy(attenuation + 3 * i, s->lights[i].attenuation, 3 * sizeof(float));
    }
    glUniform1i(glGetUniformLocation(prog, "u_light_count"), s->light_count);
    if (n > 0) {
        glUniform3fv(glGetUniformLocation(prog, "u_light_position"), n, position);
        glUniform3fv(glGetUniformLocation(prog, "u_light_ambient"), n, ambient);
        glUniform3fv(glGetUniformLocation(prog, "u_light_diffuse"), n, diffuse);
        glUniform3fv(glGetUniformLocation(prog, "u_light_specular"), n, specular);
        glUniform3fv(glGetUniformLocation(prog, "u_light_attenuation"), n, attenuation);
    }
#endif
}
/* [/docs] */

/* [docs:options] */
/* The options' uniforms, where the program has them (a program without an option has none of
 * its names, and glUniform* on location -1 does nothing): PP_LIGHT_TYPES's type, axis and cone
 * per light, PP_OUTPUT's exposure, PP_DIFFUSE_MAP's sampler on texture unit 0. */
static void set_option_uniforms(GLuint prog, const Scene *s) {
    GLint types[MAX_SCENE_LIGHTS];
    float direction[MAX_SCENE_LIGHTS * 3], spot[MAX_SCENE_LIGHTS * 3];
    int n = s->light_lines;
    for (int i = 0; i < n; i++) {
        types[i] = s->lights[i].type;
        memcpy(direction + 3 * i, s->lights[i].direction, 3 * sizeof(float));
        memcpy(spot + 3 * i, s->lights[i].spot, 3 * sizeof(float));
    }
    glUseProgram(prog);
    if (n > 0) {
        glUniform1iv(glGetUniformLocation(prog, "u_light_type"), n, types);
        glUniform3fv(glGetUniformLocation(prog, "u_light_direction"), n, direction);
        glUniform3fv(glGetUniformLocation(prog, "u_light_spot"), n, spot);
    }
    glUniform1f(glGetUniformLocation(prog, "u_exposure"), s->exposure);
    glUniform1i(glGetUniformLocation(prog, "u_diffuse_map"), 0);
}

/* A diffuse map as the harness uploads one: 8-bit sRGB texels into GL_SRGB8_ALPHA8 (GL decodes
 * them to linear before it filters), GL_LINEAR both ways, no mipmaps, GL_REPEAT, and the image's
 * bottom row first, so t = 0 is the bottom of the picture (OBJ's and glTF's v as trimesh gives
 * it). The file is a binary PPM: "P6", width, height, 255, then RGB bytes, the top row first. */
static void upload_diffuse_map(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) die(EXIT_BAD_INPUT, "diffuse_map: cannot open %s (%s)", path, strerror(errno));
    int width = 0, height = 0, maxval = 0;
    if (fscanf(f, "P6 %d %d %d", &width, &height, &maxval) != 3 || fgetc(f) == EOF || maxval != 255 ||
        width < 1 || height < 1 || width > 16384 || height > 16384)
        die(EXIT_BAD_INPUT, "diffuse_map: %s: expected a binary PPM (P6) of 8-bit texels, at most 16384 a side", path);
    size_t row = (size_t)width * 3;
    unsigned char *rgb = malloc(row * height), *rgba = malloc((size_t)width * height * 4);
    if (!rgb || !rgba) die(EXIT_BAD_INPUT, "diffuse_map: %s: too large for memory", path);
    if (fread(rgb, 1, row * height, f) != row * height)
        die(EXIT_BAD_INPUT, "diffuse_map: %s: expected %dx%d texels; the file ends early", path, width, height);
    fclose(f);
    for (int y = 0; y < height; y++) /* GL's first row is the image's last */
        for (int x = 0; x < width; x++) {
            const unsigned char *in = rgb + (size_t)(height - 1 - y) * row + 3 * x;
            unsigned char *out = rgba + 4 * ((size_t)y * width + x);
            out[0] = in[0], out[1] = in[1], out[2] = in[2], out[3] = 255;
        }
    free(rgb);
    GLuint texture;
    glGenTextures(1, &texture);
    glActiveTexture(GL_TEXTURE0); /* unit 0: u_diffuse_map */
    glBindTexture(GL_TEXTURE_2D, texture);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_SRGB8_ALPHA8, width, height, 0, GL_RGBA, GL_UNSIGNED_BYTE, rgba);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    free(rgba);
}
/* [/docs] */

/* [docs:draw] */
/* One frame: clear to the background (alpha 0), depth test on, no culling (the shading is
 * one-sided, and a closed mesh's back faces lose the depth test), draw, read back. */
static void draw_frame(const Scene *s, GLuint vao, int index_count, float *pixels) {
    glClearColor((float)s->background[0], (float)s->background[1], (float)s->background[2], 0.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    glBindVertexArray(vao);
    glDrawElements(GL_TRIANGLES, index_count, GL_UNSIGNED_INT, 0);
    /* Rows come bottom row first, which is PFM's order. */
    glReadPixels(0, 0, s->width, s->height, GL_RGBA, GL_FLOAT, pixels);
}
/* [/docs] */

/* ------------------------------------------------------------------ the image */

/* PFM, colour ("PF"): a text header "PF\nW H\n-1.0\n" (negative scale: little-endian), then
 * RGB float32 rows, the BOTTOM row first. Written to a temporary file of its own next to OUT
 * (mkstemp: OUT.XXXXXX, so no other file is touched, whatever its name) and renamed over OUT:
 * never half a file; on failure the temporary file is removed. */
static void write_pfm(const char *path, const float *rgba, int width, int height) {
    size_t len = strlen(path);
    char *tmp = malloc(len + sizeof ".XXXXXX");
    if (!tmp) die(EXIT_BAD_INPUT, "output: out of memory");
    memcpy(tmp, path, len);
    memcpy(tmp + len, ".XXXXXX", sizeof ".XXXXXX");
    int fd = mkstemp(tmp);
    if (fd < 0) die(EXIT_BAD_INPUT, "output: cannot create a file next to %s (%s)", path, strerror(errno));
    /* mkstemp makes the file 0600; the image gets what any new file gets: 0666 less the umask. */
    mode_t mask = umask(0);
    umask(mask);
    FILE *f = fdopen(fd, "wb");
    int ok = f && fchmod(fd, 0666 & ~mask) == 0;
    if (!f) close(fd);
    ok = ok && fprintf(f, "PF\n%d %d\n-1.0\n", width, height) > 0;
    float *row = malloc((size_t)width * 3 * sizeof(float));
    ok = ok && row;
    for (int y = 0; y < height && ok; y++) {
        for (int x = 0; x < width; x++) memcpy(row + 3 * x, rgba + 4 * ((size_t)y * width + x), 3 * sizeof(float));
        ok = fwrite(row, sizeof(float), (size_t)width * 3, f) == (size_t)width * 3;
    }
    free(row);
    int error = errno;
    if (f && fclose(f) != 0 && ok) ok = 0, error = errno;
    if (ok && rename(tmp, path) != 0) ok = 0, error = errno;
    if (!ok) {
        remove(tmp);
        die(EXIT_BAD_INPUT, "output: cannot write %s (%s)", path, strerror(error));
    }
    free(tmp);
}

static double now_seconds(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

int main(int argc, char **argv) {
    int frames = 0;
    if (argc == 5 && !strcmp(argv[3], "--frames")) {
        char *end;
        errno = 0;
        long n = strtol(argv[4], &end, 10);
        /* Range-checked as a long: (int)4294967297 would be 1. */
        if (end == argv[4] || *end || errno == ERANGE || n < 1 || n > INT_MAX)
            die(EXIT_BAD_INPUT, "--frames: expected an integer from 1 to %d; got '%s'", INT_MAX, argv[4]);
        frames = (int)n;
    } else if (argc != 3) {
        fprintf(stderr, "usage: %s SCENE.txt OUT.pfm [--frames N]\n", argv[0]);
        return EXIT_BAD_INPUT;
    }
    Scene scene;
    load_scene(argv[1], &scene);
    Mesh mesh = load_obj(scene.mesh);

    create_context();
    GLint max_size = 0; /* the largest renderbuffer side this GL makes */
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
    if (scene.width > max_size || scene.height > max_size)
        die(EXIT_BAD_INPUT, "%s: size: expected WIDTH HEIGHT of at most GL_MAX_RENDERBUFFER_SIZE (%d here); "
            "got %d %d", argv[1], max_size, scene.width, scene.height);
    check_version(scene.vertex, "vertex");
    check_version(scene.fragment, "fragment");
    GLuint program = link_program(scene.vertex, scene.fragment);
#ifndef PP_LIGHTS_UBO
    /* This build sets our names as plain uniforms: files whose lights are a block, or that renamed
     * ours, would draw unlit with every call a no-op; refuse them instead. */
    if (glGetUniformBlockIndex(program, "PPLights") != GL_INVALID_INDEX)
        die(EXIT_BAD_INPUT, "%s: its lights are the uniform block PPLights; draw it with the _ubo build",
            scene.fragment);
    if (glGetUniformLocation(program, "u_light_count") < 0)
        die(EXIT_BAD_INPUT, "%s: no uniform u_light_count; this program sets phongpack's own names (an export "
            "with --rename is not drawn here)", scene.fragment);
#endif
    int capacity = light_capacity(program);
    if (scene.light_lines > capacity)
        die(EXIT_BAD_INPUT, "light: %d light lines given but %s holds %d (its MAX_LIGHTS)", scene.light_lines,
            scene.fragment, capacity);
    create_target(scene.width, scene.height);
    GLuint vao = upload_mesh(&mesh);
    set_uniforms(program, &scene);
    set_option_uniforms(program, &scene);
    if (scene.diffuse_map[0]) upload_diffuse_map(scene.diffuse_map);

    float *pixels = malloc((size_t)scene.width * scene.height * 4 * sizeof(float));
    if (!pixels) die(EXIT_BAD_INPUT, "size: %dx%d is too large for memory", scene.width, scene.height);
    draw_frame(&scene, vao, mesh.index_count, pixels);  /* also the warm-up of --frames */
    if (frames) {
        /* Each frame as the harness times one: draw and read back (glReadPixels waits for the GPU). */
        /* The fastest frame too: on a busy machine it is the steadiest figure of the cost. */
        double start = now_seconds(), best = INFINITY;
        for (int i = 0; i < frames; i++) {
            double t = now_seconds();
            draw_frame(&scene, vao, mesh.index_count, pixels);
            t = now_seconds() - t;
            best = t < best ? t : best;
        }
        double seconds = now_seconds() - start;
        printf("frames %d seconds %.6f ms_per_frame %.4f fps %.2f best_ms %.4f gl %s\n", frames, seconds,
               1e3 * seconds / frames, frames / seconds, 1e3 * best, (const char *)glGetString(GL_VERSION));
    }
    GLenum error = glGetError();
    if (error != GL_NO_ERROR) die(EXIT_NO_GL, "GL error 0x%04x while drawing", error);
    write_pfm(argv[2], pixels, scene.width, scene.height);
    free(pixels);
    return 0;
}
