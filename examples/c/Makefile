# Builds the C example four times from one source: for OpenGL 3.3 core and for OpenGL ES 3.0,
# each with the light arrays and with the light block of `phongpack export --lights ubo` (_ubo).
#   make -C examples/c            -> examples/c/build/phongpack_example_gl, _gles, _gl_ubo, _gles_ubo
#   make -C examples/c BUILD=DIR  -> the same into DIR (the tests build into a temporary folder)
CC ?= cc
CFLAGS ?= -O2 -std=c99 -Wall -Wextra -Werror
BUILD ?= build
SRC := phongpack_example.c

.PHONY: all clean
all: $(BUILD)/phongpack_example_gl $(BUILD)/phongpack_example_gles \
     $(BUILD)/phongpack_example_gl_ubo $(BUILD)/phongpack_example_gles_ubo

$(BUILD)/phongpack_example_gl: $(SRC)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -o $@ $(SRC) -lEGL -lGL -lm

$(BUILD)/phongpack_example_gles: $(SRC)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -DPP_GLES -o $@ $(SRC) -lEGL -lGLESv2 -lm

$(BUILD)/phongpack_example_gl_ubo: $(SRC)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -DPP_LIGHTS_UBO -o $@ $(SRC) -lEGL -lGL -lm

$(BUILD)/phongpack_example_gles_ubo: $(SRC)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -DPP_GLES -DPP_LIGHTS_UBO -o $@ $(SRC) -lEGL -lGLESv2 -lm

clean:
	rm -rf $(BUILD)
