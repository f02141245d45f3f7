/* tests/bare_host.c's model: the native GGAidedNavigator. A row of its READINGS.csv
 * holds all its Real inputs (the readings, then the aiding), then its Boolean inputs
 * (the aiding flags, 0 or 1), set before each step. */
#include "ggaided_variables.h"

#define MODEL GGAIDED_MODEL_IDENTIFIER
#define NIN GGAIDED_NINPUTS
#define NOUT GGAIDED_NOUTPUTS
#define FIRST_INPUT GGAIDED_FIRST_INPUT
#define FIRST_OUTPUT GGAIDED_FIRST_OUTPUT
#define NSCALARS GGAIDED_NSCALARS
#define VR_L GGAIDED_VR_L

/* FMI 3.0: the input variables a, baro_h, gnss_r, gnss_v, st_q; the outputs from r to
 * P (the Boolean inputs follow). */
#define VR3_L GGAIDED3_VR_L
#define FIRST_INPUT3 GGAIDED3_VR_a
#define FIRST_OUTPUT3 GGAIDED3_VR_r
#define END_OUTPUT3 (GGAIDED3_VR_P + 1)
#define NBOOL GGAIDED_NBOOLEANS
#define FIRST_BOOLEAN GGAIDED_FIRST_BOOLEAN
