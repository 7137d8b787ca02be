/* pi and ln 2, which -std=c99's math.h does not define */
#ifndef PLANT_MATH_CONSTANTS_H
#define PLANT_MATH_CONSTANTS_H
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#ifndef M_LN2
#define M_LN2 0.69314718055994530942
#endif
#endif
