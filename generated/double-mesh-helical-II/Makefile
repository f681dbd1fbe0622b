# Builds the stand-alone example for model 'double-mesh-helical-II' with a C compiler alone.
CC ?= gcc
CFLAGS ?= -O2
LDLIBS = -lm

simulate: main.c double_mesh_helical_II.c double_mesh_helical_II.h model_info.h
	$(CC) $(CFLAGS) -o $@ main.c double_mesh_helical_II.c $(LDLIBS)

run: simulate
	./simulate 1000 20

clean:
	rm -f simulate

.PHONY: run clean
