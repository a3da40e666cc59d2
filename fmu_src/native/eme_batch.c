/*
 * eme_batch.c - whole-path simulation entry point of the compiled EME backend
 * (eme_cosim.fmu.native_sim), built into its own shared library, never into an FMU.
 *
 * The model numerics are the generated eme_model.c of the native FMU (same template, same
 * generator, same arithmetic as eme_cosim.eme.model.EMEModel); this file only adds the loop
 * of EMEModel.simulate over the rows of an input path: the inputs of row k are held over
 * [t_k, t_k+1) and integrated with n_sub[k] equal classical RK4 sub-steps, and the outputs
 * are evaluated at every row from the state and that row's inputs.
 *
 * eme_model.c is included rather than linked: its numerics (rk4_step, outputs) are static
 * so that the FMU exports nothing but the fmi2* functions; one translation unit reaches
 * them without changing the FMU's sources and lets the compiler inline the model into the
 * loop. The library is generated once per model structure (names, roles, polynomial order)
 * and the coefficients are passed at every call, so identifying a new model of a known
 * structure needs no compilation.
 *
 * Scaling, input checks, the steady-state start and the domain policy stay in Python
 * (EMEModel.simulate), so messages and warnings are those of the Python backend.
 */
#include "eme_model.c"

#if defined(__GNUC__) && !defined(_WIN32)
#define EME_BATCH_EXPORT __attribute__((visibility("default")))
#else
#define EME_BATCH_EXPORT
#endif

/* Version of the calling convention below; checked by the Python side before any call. */
#define EME_BATCH_ABI 1

/* Return codes of eme_simulate_path. */
#define EME_BATCH_OK 0
#define EME_BATCH_BAD_COEFFICIENT_COUNT (-1)
#define EME_BATCH_BAD_ROW_COUNT (-2)
#define EME_BATCH_BAD_SUBSTEPS (-3)

/* The model's messages go nowhere here: the only caller that logs is eme_model_reset's
 * steady state, which the batch never calls (Python computes the start state). */
void eme_log(void *env, fmi2Status status, const char *category, const char *format, ...)
{
    (void)env;
    (void)status;
    (void)category;
    (void)format;
}

/* ABI version and sizes, so the caller can check that a cached library fits the model. */
EME_BATCH_EXPORT int eme_batch_info(int *nx, int *nu, int *ny, int *n_coefficients)
{
    *nx = NX;
    *nu = NU;
    *ny = NY;
    *n_coefficients = N_COEFFICIENTS;
    return EME_BATCH_ABI;
}

/*
 * Simulate a whole input path (EMEModel.simulate, integrate.rk4_path).
 *
 *   k       [n_k]           coefficients in CoefficientIndex order (n_k == N_COEFFICIENTS)
 *   u       [n_rows][NU]    normalised inputs, row k held over interval k
 *   dt      [n_rows - 1]    row intervals [s]
 *   n_sub   [n_rows - 1]    RK4 sub-steps per interval (>= 1)
 *   x0      [NX]            normalised states at the first row
 *   x_out   [n_rows][NX]    normalised states at every row (x_out[0] = x0)
 *   y_out   [n_rows][NY]    normalised outputs at every row (EMEModel.output)
 *
 * Non-finite states are propagated, not trapped: the caller checks them after the loop, as
 * the Python backend does. Returns EME_BATCH_OK or a negative code on a bad argument.
 */
EME_BATCH_EXPORT int eme_simulate_path(const double *k, int n_k, const double *u,
                                       const double *dt, const long long *n_sub, long n_rows,
                                       const double *x0, double *x_out, double *y_out)
{
    EmeModel m;
    double x[NX], alpha[NALPHA];
    long row;
    int i;
    if (n_k != N_COEFFICIENTS) {
        return EME_BATCH_BAD_COEFFICIENT_COUNT;
    }
    if (n_rows < 1) {
        return EME_BATCH_BAD_ROW_COUNT;
    }
    for (row = 0; row + 1 < n_rows; row++) {
        if (n_sub[row] < 1) {
            return EME_BATCH_BAD_SUBSTEPS;
        }
    }
    /* only the coefficients of the instance block are used by the numerics */
    memset(&m, 0, sizeof m);
    memcpy(m.k, k, sizeof m.k);
    memcpy(x, x0, sizeof x);
    for (row = 0; row < n_rows; row++) {
        const double *u_row = u + row * NU;
        if (row > 0) {
            /* inputs of the previous row held over its interval, equal sub-steps */
            const double *u_held = u_row - NU;
            long long steps = n_sub[row - 1], s;
            double h = dt[row - 1] / (double)steps;
            for (s = 0; s < steps; s++) {
                rk4_step(&m, x, u_held, h);
            }
        }
        for (i = 0; i < NX; i++) {
            x_out[row * NX + i] = x[i];
        }
        outputs(&m, x, u_row, y_out + row * NY, alpha);
    }
    return EME_BATCH_OK;
}
