/* main.c -- replay a CSV of controller inputs through the exported MPC (an example of a
 * plain C loop; the same for every export).
 *
 * Input (argv[1], or stdin): a header line, then one row per sample:
 *   x_m, xdot_m_per_s, r1_kN, ..., rN_kN        (N = TSMPC_HORIZON)
 * Output (stdout): "u_V,status" per row, the voltage with 17 significant digits.
 * Build: cc -std=c99 -O2 main.c twostage_mpc.c -lm -o replay
 */
#include <stdio.h>

#include "twostage_mpc.h"

/* Static storage: the constrained module's state holds its QP workspace. */
static tsmpc_state mpc;
static double r[TSMPC_HORIZON];

int main(int argc, char **argv)
{
    FILE *in = argc > 1 ? fopen(argv[1], "r") : stdin;
    double y[TSMPC_NY], u;
    int c, i, row, status;
    if (in == NULL) {
        fprintf(stderr, "cannot open %s\n", argv[1]);
        return 2;
    }
    while ((c = fgetc(in)) != EOF && c != '\n') {
    }  /* skip the header */
    tsmpc_init(&mpc, 0.0);
    printf("u_V,status\n");
    for (row = 2;; ++row) {
        const int got = fscanf(in, " %lf , %lf", &y[0], &y[1]);
        if (got == EOF) break;  /* the end of the file */
        if (got != 2) {
            fprintf(stderr, "row %d: not two numbers x_m, xdot_m_per_s\n", row);
            return 2;
        }
        for (i = 0; i < TSMPC_HORIZON; ++i) {
            if (fscanf(in, " , %lf", &r[i]) != 1) {
                fprintf(stderr, "row %d: fewer than %d references\n", row, TSMPC_HORIZON);
                return 2;
            }
        }
        status = tsmpc_step(&mpc, y, r, &u);
        printf("%.17g,%d\n", u, status);
    }
    if (in != stdin) fclose(in);
    return 0;
}
