#pragma once
/// \file
/// The SLICOT routines more than one benchmark calls (libslicot, Fortran calling convention:
/// every argument by pointer, hidden lengths of the character arguments last).

#include <cstddef>

extern "C" {
// SB02OD: CARE / DARE by the generalized Schur method on the extended pencil.
void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo,
             const char* jobl, const char* sort, const int* n, const int* m, const int* p,
             const double* a, const int* lda, const double* b, const int* ldb, const double* q,
             const int* ldq, const double* r, const int* ldr, const double* l, const int* ldl,
             double* rcond, double* x, const int* ldx, double* alfar, double* alfai,
             double* beta, double* s, const int* lds, double* t, const int* ldt, double* u,
             const int* ldu, const double* tol, int* iwork, double* dwork, const int* ldwork,
             int* bwork, int* info, std::size_t, std::size_t, std::size_t, std::size_t,
             std::size_t, std::size_t);
// SB03MD: Lyapunov / Stein equations by Bartels-Stewart on the real Schur form.
void sb03md_(const char* dico, const char* job, const char* fact, const char* trana, const int* n,
             double* a, const int* lda, double* u, const int* ldu, double* c, const int* ldc,
             double* scale, double* sep, double* ferr, double* wr, double* wi, int* iwork,
             double* dwork, const int* ldwork, int* info, std::size_t dico_len,
             std::size_t job_len, std::size_t fact_len, std::size_t trana_len);
}
