/* The typed interface of the test "laws": what a parent plug-in gets from sub_open. */
#ifndef TEST_LAW_H
#define TEST_LAW_H

#define TEST_LAW_IFACE "test_law"

typedef struct test_law_iface {
  double (*stress)(const void *config, double strain);
} test_law_iface;

#endif
