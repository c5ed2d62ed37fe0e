// The SLICOT routines the tests and benchmarks compare Kestrel against (Debian libslicot-dev;
// a reference only, never linked into Kestrel's libraries). Fortran 77 calling convention as
// gfortran compiles it: every argument by pointer, and the hidden lengths of the character
// arguments appended as size_t, in order. Available through the kestrel_slicot_reference
// target, which also defines KESTREL_HAVE_SLICOT.
#pragma once

#include <complex>
#include <cstddef>

extern "C" {

// BB01AD / BB02AD: the CAREX / DAREX benchmark collections (Benner, Laub, Mehrmann).
void bb01ad_(const char* def, int* nr, double* dpar, int* ipar, int* bpar, char* chpar, int* vec,
             int* n, int* m, int* p, double* a, int* lda, double* b, int* ldb, double* c, int* ldc,
             double* g, int* ldg, double* q, int* ldq, double* x, int* ldx, double* dwork,
             int* ldwork, int* info, std::size_t def_len, std::size_t chpar_len);
void bb02ad_(const char* def, int* nr, double* dpar, int* ipar, int* bpar, char* chpar, int* vec,
             int* n, int* m, int* p, double* a, int* lda, double* b, int* ldb, double* c, int* ldc,
             double* q, int* ldq, double* r, int* ldr, double* s, int* lds, double* x, int* ldx,
             double* dwork, int* ldwork, int* info, std::size_t def_len, std::size_t chpar_len);

// SB02MD: CARE / DARE by the Schur method on the Hamiltonian / symplectic matrix.
void sb02md_(const char* dico, const char* hinv, const char* uplo, const char* scal,
             const char* sort, const int* n, double* a, const int* lda, double* g, const int* ldg,
             double* q, const int* ldq, double* rcond, double* wr, double* wi, double* s,
             const int* lds, double* u, const int* ldu, int* iwork, double* dwork,
             const int* ldwork, int* bwork, int* info, std::size_t, std::size_t, std::size_t,
             std::size_t, std::size_t);

// SB02OD: CARE / DARE by the generalized Schur method on the extended pencil.
void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo,
             const char* jobl, const char* sort, const int* n, const int* m, const int* p,
             const double* a, const int* lda, const double* b, const int* ldb, const double* q,
             const int* ldq, const double* r, const int* ldr, const double* l, const int* ldl,
             double* rcond, double* x, const int* ldx, double* alfar, double* alfai, double* beta,
             double* s, const int* lds, double* t, const int* ldt, double* u, const int* ldu,
             const double* tol, int* iwork, double* dwork, const int* ldwork, int* bwork, int* info,
             std::size_t, std::size_t, std::size_t, std::size_t, std::size_t, std::size_t);

// SB02RD: CARE / DARE with the condition estimate and forward-error bound (JOB = 'A').
void sb02rd_(const char* job, const char* dico, const char* hinv, const char* trana,
             const char* uplo, const char* scal, const char* sort, const char* fact,
             const char* lyapun, const int* n, double* a, const int* lda, double* t, const int* ldt,
             double* v, const int* ldv, double* g, const int* ldg, double* q, const int* ldq,
             double* x, const int* ldx, double* sep, double* rcond, double* ferr, double* wr,
             double* wi, double* s, const int* lds, int* iwork, double* dwork, const int* ldwork,
             int* bwork, int* info, std::size_t, std::size_t, std::size_t, std::size_t,
             std::size_t, std::size_t, std::size_t, std::size_t, std::size_t);

// SB03MD: op(A)'X + X op(A) = scale C ('C') or op(A)'X op(A) - X = scale C ('D'); C is
// overwritten by X.
void sb03md_(const char* dico, const char* job, const char* fact, const char* trana, const int* n,
             double* a, const int* lda, double* u, const int* ldu, double* c, const int* ldc,
             double* scale, double* sep, double* ferr, double* wr, double* wi, int* iwork,
             double* dwork, const int* ldwork, int* info, std::size_t, std::size_t, std::size_t,
             std::size_t);

// SB10AD: H-inf optimal output-feedback controller by gamma iteration.
void sb10ad_(const int* job, const int* n, const int* m, const int* np, const int* ncon,
             const int* nmeas, double* gamma, const double* a, const int* lda, const double* b,
             const int* ldb, const double* c, const int* ldc, const double* d, const int* ldd,
             double* ak, const int* ldak, double* bk, const int* ldbk, double* ck, const int* ldck,
             double* dk, const int* lddk, double* ac, const int* ldac, double* bc, const int* ldbc,
             double* cc, const int* ldcc, double* dc, const int* lddc, double* rcond,
             const double* gtol, const double* actol, int* iwork, const int* liwork, double* dwork,
             const int* ldwork, int* bwork, const int* lbwork, int* info);

// AB08ND: finite invariant zeros and the normal rank of (A, B, C, D).
void ab08nd_(const char* equil, const int* n, const int* m, const int* p, double* a,
             const int* lda, double* b, const int* ldb, double* c, const int* ldc, double* d,
             const int* ldd, int* nu, int* rank, int* dinfz, int* nkror, int* nkrol, int* infz,
             int* kronr, int* kronl, double* af, const int* ldaf, double* bf, const int* ldbf,
             const double* tol, int* iwork, double* dwork, const int* ldwork, int* info,
             std::size_t equil_len);

// AB13DD: L-inf norm of C (lambda E - A)^-1 B + D.
void ab13dd_(const char* dico, const char* jobe, const char* equil, const char* jobd,
             const int* n, const int* m, const int* p, double* fpeak, double* a, const int* lda,
             double* e, const int* lde, double* b, const int* ldb, double* c, const int* ldc,
             double* d, const int* ldd, double* gpeak, const double* tol, int* iwork,
             double* dwork, const int* ldwork, std::complex<double>* cwork, const int* lcwork,
             int* info, std::size_t dico_len, std::size_t jobe_len, std::size_t equil_len,
             std::size_t jobd_len);

// TB01ID: balances [A B; C 0] by a diagonal state scaling.
void tb01id_(const char* job, const int* n, const int* m, const int* p, double* maxred, double* a,
             const int* lda, double* b, const int* ldb, double* c, const int* ldc, double* scale,
             int* info, std::size_t job_len);

// TB05AD: frequency response C (jw I - A)^-1 B.
void tb05ad_(const char* baleig, const char* inita, const int* n, const int* m, const int* p,
             const std::complex<double>* freq, double* a, const int* lda, double* b,
             const int* ldb, double* c, const int* ldc, double* rcond, std::complex<double>* g,
             const int* ldg, double* evre, double* evim, std::complex<double>* hinvb,
             const int* ldhinv, int* iwork, double* dwork, const int* ldwork,
             std::complex<double>* zwork, const int* lzwork, int* info, std::size_t baleig_len,
             std::size_t inita_len);

}  // extern "C"
