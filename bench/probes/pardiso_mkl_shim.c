/* A probe, not part of the package: Ipopt's runtime-loaded "pardiso" linear solver
   (the pardiso-project.org >= 4.0 interface, option pardisolib) on top of Intel MKL's
   PARDISO, which the casadi wheel's Ipopt cannot load itself (pardisomkl is not compiled
   in). bench/findings.md, "2026-12-20: MKL PARDISO in place of MUMPS", has what it
   measured.

   Build and run (MKL from PyPI into a side prefix, not the project's venv):
     pip install --prefix /tmp/mklp mkl
     gcc -O2 -shared -fPIC -Wall -o /tmp/libpardiso_mkl_shim.so \
       bench/probes/pardiso_mkl_shim.c -ldl
     TRAJ_GEN_MKL_RT=/tmp/mklp/lib/libmkl_rt.so.3 LD_LIBRARY_PATH=/tmp/mklp/lib \
     MKL_THREADING_LAYER=SEQUENTIAL python -m bench.sweep --nodes 14 --seed 0 \
       --ladder '{ipopt_extra: {linear_solver: pardiso,
                                pardisolib: /tmp/libpardiso_mkl_shim.so}}'

   The two APIs differ in pardisoinit's arguments, a trailing DPARM on pardiso, and a few
   IPARM entries that MKL reserves. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*mkl_init_t)(void *, const int *, int *);
typedef void (*mkl_pardiso_t)(void *, const int *, const int *, const int *, const int *,
                              const int *, const void *, const int *, const int *, int *,
                              const int *, int *, const int *, void *, void *, int *);

static mkl_init_t mkl_init = NULL;
static mkl_pardiso_t mkl_pardiso = NULL;

static int load_mkl(void) {
  if (mkl_pardiso) return 0;
  const char *path = getenv("TRAJ_GEN_MKL_RT");
  void *h = dlopen(path ? path : "libmkl_rt.so.3", RTLD_NOW | RTLD_LOCAL);
  if (!h) { fprintf(stderr, "traj_gen pardiso shim: %s\n", dlerror()); return -1; }
  mkl_init = (mkl_init_t)dlsym(h, "pardisoinit");
  mkl_pardiso = (mkl_pardiso_t)dlsym(h, "pardiso");
  return (mkl_init && mkl_pardiso) ? 0 : -1;
}

void pardiso_ipopt_newinterface(void) {}
void pardiso_exist_parallel(void) {}

void pardisoinit(void *pt, const int *mtype, const int *solver, int *iparm, double *dparm,
                 int *error) {
  (void)solver; (void)dparm;
  if (load_mkl() != 0) { *error = -10; return; }
  mkl_init(pt, mtype, iparm);
  *error = 0;
}

/* MKL reads IPARM on every call; Ipopt fills it with pardiso-project values. */
static void to_mkl(int *iparm) {
  iparm[2] = 0;                            /* reserved in MKL (project: processors) */
  iparm[24] = 0;                           /* sequential solve, as Ipopt's MKL interface */
  iparm[28] = 0; iparm[29] = 0; iparm[31] = 0;  /* reserved in MKL */
}

void pardiso(void *pt, const int *maxfct, const int *mnum, const int *mtype, const int *phase,
             const int *n, const void *a, const int *ia, const int *ja, int *perm,
             const int *nrhs, int *iparm, const int *msglvl, void *b, void *x, int *error,
             double *dparm) {
  (void)dparm;
  if (load_mkl() != 0) { *error = -10; return; }
  to_mkl(iparm);
  mkl_pardiso(pt, maxfct, mnum, mtype, phase, n, a, ia, ja, perm, nrhs, iparm, msglvl, b, x,
              error);
}
