/* Names of a generated robot library's functions and sizes, from -DPREFIX (its name) and
 * -DPREFIX_UPPER: ROBOT(closure) is <robot>_closure, NP its pose size, and so on. Shared by the
 * C test harnesses (tests/c/check_generated.c, tests/c/check_null.c, tests/fuzz/harness.c). */
#ifndef ROBOT_MACROS_H
#define ROBOT_MACROS_H

#define CAT2(a, b) a##_##b
#define CAT(a, b) CAT2(a, b)
#define ROBOT(n) CAT(PREFIX, n)
#define NP CAT(PREFIX_UPPER, NPOSE)
#define M CAT(PREFIX_UPPER, M)
#define NPAR CAT(PREFIX_UPPER, NPARAMS)
#define NSUB CAT(PREFIX_UPPER, NSUBSETS)
#define NSCH CAT(PREFIX_UPPER, NSCHEMES)
#define DOF CAT(PREFIX_UPPER, DOF)
#define MAXP CAT(PREFIX_UPPER, MAX_PASSIVE)
#define ROWS (M + CAT(PREFIX_UPPER, NPASSIVE)) /* closure rows: legs, then passive constraints */

#endif
