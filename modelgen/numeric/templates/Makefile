# Builds the stand-alone example for model '@MODEL@' with a C compiler alone.
CC ?= gcc
CFLAGS ?= -O2
LDLIBS = -lm

simulate: main.c @PREFIX@.c @PREFIX@.h model_info.h
	$(CC) $(CFLAGS) -o $@ main.c @PREFIX@.c $(LDLIBS)

run: simulate
	./simulate 1000 20

clean:
	rm -f simulate

.PHONY: run clean
