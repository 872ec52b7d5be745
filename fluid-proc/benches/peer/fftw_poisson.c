/* Peer benchmark for fluid-proc's transform_bench: the same pressure Poisson solve
 * (7-point Laplacian, Neumann at every face: DCT-II forward, divide by the eigenvalues,
 * DCT-III inverse) on 150 x 100 x 100 with FFTW's r2r transforms (REDFT10 / REDFT01).
 * Built and run by fftw_peer.sh; prints ms per solve, median of 7. */
#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }

int main(int argc, char **argv) {
    int threads = argc > 1 ? atoi(argv[1]) : 1;
    const int nx = 150, ny = 100, nz = 100;
    const double h = 1e-7;
    const size_t n = (size_t)nx * ny * nz;
    fftw_init_threads();
    fftw_plan_with_nthreads(threads);
    double *f = fftw_malloc(sizeof(double) * n), *w = fftw_malloc(sizeof(double) * n);
    /* FFTW is row-major: the last dimension (x here) is contiguous, as in fluid-proc. */
    fftw_plan fwd = fftw_plan_r2r_3d(nz, ny, nx, f, w, FFTW_REDFT10, FFTW_REDFT10, FFTW_REDFT10, FFTW_MEASURE);
    fftw_plan inv = fftw_plan_r2r_3d(nz, ny, nx, w, f, FFTW_REDFT01, FFTW_REDFT01, FFTW_REDFT01, FFTW_MEASURE);
    double *lx = malloc(sizeof(double) * nx), *ly = malloc(sizeof(double) * ny), *lz = malloc(sizeof(double) * nz);
    for (int i = 0; i < nx; i++) lx[i] = 4.0 * pow(sin(M_PI * i / (2.0 * nx)), 2) / (h * h);
    for (int j = 0; j < ny; j++) ly[j] = 4.0 * pow(sin(M_PI * j / (2.0 * ny)), 2) / (h * h);
    for (int k = 0; k < nz; k++) lz[k] = 4.0 * pow(sin(M_PI * k / (2.0 * nz)), 2) / (h * h);
    const double norm = 1.0 / (8.0 * nx * ny * nz);
    double times[7];
    for (int r = 0; r < 7; r++) {
        srand(1);
        for (size_t q = 0; q < n; q++) f[q] = rand() / (double)RAND_MAX - 0.5;
        double t0 = now();
        fftw_execute(fwd);
        for (int k = 0; k < nz; k++)
            for (int j = 0; j < ny; j++)
                for (int i = 0; i < nx; i++) {
                    size_t q = ((size_t)k * ny + j) * nx + i;
                    double lam = lx[i] + ly[j] + lz[k];
                    w[q] = lam > 0.0 ? w[q] * norm / lam : 0.0;
                }
        fftw_execute(inv);
        times[r] = now() - t0;
    }
    qsort(times, 7, sizeof(double), cmp);
    printf("fftw %s: %d thread(s) pressure Poisson 150x100x100 %.1f ms/solve\n", fftw_version, threads, times[3] * 1e3);
    return 0;
}
