/* cardiosph fit: see fit.c. */
#ifndef CSPH_CLI_FIT_H
#define CSPH_CLI_FIT_H

/* argv as given to the command (argv[1] is "fit"); returns the exit code. */
int fit_main(int argc, char **argv);

#endif
