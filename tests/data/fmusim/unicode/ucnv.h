/* The two ICU types that libxml2's <libxml/encoding.h> names when libxml2 was built with ICU
   (Debian's is). fmusim calls no ICU function, so their layout does not matter here. */
typedef struct UConverter UConverter;
typedef unsigned short UChar;
