# @BANNER@
# make            -> libspidersym.a (static) and libspidersym.so (shared); only libm is needed.
CC ?= cc
CFLAGS ?= -O2 -std=c99 -ffp-contract=off -Wall -Wextra -pedantic
SRC = @SRC@
OBJ = $(SRC:.c=.o)

all: libspidersym.a libspidersym.so

%.o: %.c
	$(CC) $(CFLAGS) -fPIC -c $< -o $@

libspidersym.a: $(OBJ)
	$(AR) rcs $@ $(OBJ)

libspidersym.so: $(OBJ)
	$(CC) -shared $(OBJ) -lm -o $@

clean:
	rm -f $(OBJ) libspidersym.a libspidersym.so

.PHONY: all clean
