/* tests/bare_host.c's model: the native GGNavigator (the default). Its inputs are the
 * 18 readings of READINGS.csv; the outputs follow the step. */
#include "ggnav_variables.h"

#define MODEL GGNAV_MODEL_IDENTIFIER
#define NIN GGNAV_NINPUTS
#define NOUT GGNAV_NOUTPUTS
#define FIRST_INPUT GGNAV_FIRST_INPUT
#define FIRST_OUTPUT GGNAV_FIRST_OUTPUT
#define NSCALARS GGNAV_NSCALARS
#define VR_L GGNAV_VR_L

/* FMI 3.0: the input variable a[6, 3]; the outputs r, v, g, w, q, lat, lon, h. */
#define VR3_L GGNAV3_VR_L
#define FIRST_INPUT3 GGNAV3_VR_a
#define FIRST_OUTPUT3 GGNAV3_VR_r
#define END_OUTPUT3 GGNAV3_NVARIABLES

/* A header "ggnav_variables.h" that names another model's variables GGNAV_* (an older
 * way to drive the aided navigator; -DBARE_HOST_MODEL='"bare_host_ggaided.h"' is the
 * way now) may carry Boolean inputs. */
#ifdef GGNAV_NBOOLEANS
#define NBOOL GGNAV_NBOOLEANS
#define FIRST_BOOLEAN GGNAV_FIRST_BOOLEAN
#endif
