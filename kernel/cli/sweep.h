/* cardiosph sweep: see sweep.c. */
#ifndef CSPH_CLI_SWEEP_H
#define CSPH_CLI_SWEEP_H

/* argv as given to the command (argv[1] is "sweep"); returns the exit code. */
int sweep_main(int argc, char **argv);

#endif
