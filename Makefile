# Thin wrapper for the README's two commands. Each installs what is missing
# (scripts/install-deps.sh: the demo set for demo, everything CI needs for
# test) and drives CMake through its presets.
.PHONY: all deps demo test clean

all: demo

deps:
	sh scripts/install-deps.sh

demo:
	sh scripts/install-deps.sh demo
	cmake --preset release
	cmake --build --preset release -j 2
	sh scripts/demo.sh build/release

test: deps
	cmake --preset test
	cmake --build --preset test -j 2
	ctest --preset test

clean:
	rm -rf build
