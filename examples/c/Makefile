# Builds the C example twice from one source: for OpenGL 3.3 core and for OpenGL ES 3.0.
#   make -C examples/c            -> examples/c/build/phongpack_example_gl and _gles
#   make -C examples/c BUILD=DIR  -> the same into DIR (the tests build into a temporary folder)
CC ?= cc
CFLAGS ?= -O2 -std=c99 -Wall -Wextra -Werror
BUILD ?= build
SRC := phongpack_example.c

.PHONY: all clean
all: $(BUILD)/phongpack_example_gl $(BUILD)/phongpack_example_gles

$(BUILD)/phongpack_example_gl: $(SRC)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -o $@ $(SRC) -lEGL -lGL -lm

$(BUILD)/phongpack_example_gles: $(SRC)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -DPP_GLES -o $@ $(SRC) -lEGL -lGLESv2 -lm

clean:
	rm -rf $(BUILD)
