/* main.c -- replay a CSV of controller inputs through the exported MPC (an example of a
 * plain C loop; the same for every export).
 *
 * Input (argv[1], or stdin): an optional header line, then one row per sample:
 *   x_m, xdot_m_per_s, r1_kN, ..., rN_kN        (N = TSMPC_HORIZON)
 * A first line that starts with a number is a row (a file without a header loses nothing);
 * blank lines are skipped. Each row must hold exactly 2 + N numbers; an error names its
 * line of the file (1-based) and exits 2, as does a file that cannot be read (a folder).
 * Output (stdout): "u_V,status" per row, the voltage with 17 significant digits.
 * Build: cc -std=c99 -O2 main.c twostage_mpc.c -lm -o replay
 */
#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "twostage_mpc.h"

/* The longest line read: 2 + N numbers of up to 25 characters each, and room to spare. */
#define LINE_MAX_CHARS (64 + 32 * (TSMPC_HORIZON + 2))

/* Static storage: the constrained module's state holds its QP workspace. */
static tsmpc_state mpc;
static double r[TSMPC_HORIZON];
static char line[LINE_MAX_CHARS + 2];

/* The next number of a row at *p, after a comma unless it is the first: 1, else 0. */
static int next_number(char **p, int first, double *value)
{
    char *end;
    while (**p == ' ' || **p == '\t') ++*p;
    if (!first) {
        if (**p != ',') return 0;
        ++*p;
    }
    errno = 0;
    *value = strtod(*p, &end);
    if (end == *p) return 0;
    *p = end;
    return 1;
}

static int blank(const char *s)
{
    while (*s != '\0' && isspace((unsigned char)*s)) ++s;
    return *s == '\0';
}

static int starts_with_number(const char *s)
{
    while (*s == ' ' || *s == '\t') ++s;
    return isdigit((unsigned char)*s) || *s == '-' || *s == '+' || *s == '.';
}

int main(int argc, char **argv)
{
    const char *name = argc > 1 ? argv[1] : "<stdin>";
    FILE *in = argc > 1 ? fopen(argv[1], "r") : stdin;
    double y[TSMPC_NY], u;
    int i, status, lineno = 0;
    if (in == NULL) {
        fprintf(stderr, "cannot open %s: %s\n", name, strerror(errno));
        return 2;
    }
    tsmpc_init(&mpc, 0.0);
    printf("u_V,status\n");
    while (fgets(line, sizeof(line), in) != NULL) {
        char *p = line;
        const size_t len = strlen(line);
        ++lineno;
        if (len > LINE_MAX_CHARS && line[len - 1] != '\n') {
            fprintf(stderr, "line %d: longer than %d characters\n", lineno, LINE_MAX_CHARS);
            return 2;
        }
        if (blank(line)) continue;
        if (lineno == 1 && !starts_with_number(line)) continue; /* the header */
        if (!next_number(&p, 1, &y[0]) || !next_number(&p, 0, &y[1])) {
            fprintf(stderr, "line %d: not two numbers x_m, xdot_m_per_s\n", lineno);
            return 2;
        }
        for (i = 0; i < TSMPC_HORIZON; ++i) {
            if (!next_number(&p, 0, &r[i])) {
                fprintf(stderr, "line %d: fewer than %d references\n", lineno, TSMPC_HORIZON);
                return 2;
            }
        }
        if (!blank(p)) {
            fprintf(stderr, "line %d: more than %d references, or not a number after them\n",
                    lineno, TSMPC_HORIZON);
            return 2;
        }
        status = tsmpc_step(&mpc, y, r, &u);
        printf("%.17g,%d\n", u, status);
    }
    if (ferror(in)) {
        fprintf(stderr, "cannot read %s: %s\n", name, strerror(errno));
        return 2;
    }
    if (in != stdin) fclose(in);
    return 0;
}
