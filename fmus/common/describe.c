/* Prints the modelDescription.xml of the model it is linked with, from the model's variable table.
 * usage: describe GUID > modelDescription.xml   (the build links it with one fmus/<kind>/model.c) */
#include <stdio.h>
#include <string.h>

#include "fmi2_wrapper.h"

static const char *SOURCES[] = {"fmi2_wrapper.c", "model.c", "laws.c"};

static void put_escaped(const char *s) {
    for (; *s; s++) {
        switch (*s) {
            case '&': fputs("&amp;", stdout); break;
            case '<': fputs("&lt;", stdout); break;
            case '>': fputs("&gt;", stdout); break;
            case '"': fputs("&quot;", stdout); break;
            default: putchar(*s);
        }
    }
}

static void put_sources(void) {
    size_t i;
    printf("    <SourceFiles>\n");
    for (i = 0; i < sizeof SOURCES / sizeof SOURCES[0]; i++) printf("      <File name=\"%s\"/>\n", SOURCES[i]);
    printf("    </SourceFiles>\n");
}

static int is_state(int vr) {
    int i;
    for (i = 0; i < MODEL.n_states; i++)
        if (MODEL.state_vr[i] == vr) return 1;
    return 0;
}

static int is_derivative(int vr) {
    int i;
    for (i = 0; i < MODEL.n_states; i++)
        if (MODEL.deriv_vr[i] == vr) return 1;
    return 0;
}

/* the indices (value reference + 1), in increasing order, of the variables in `deps` */
static void put_dependencies(unsigned deps) {
    int i, first = 1;
    for (i = 0; i < MODEL.n_vars && i < 32; i++)
        if (deps & HC_DEP(i)) {
            printf(first ? "%d" : " %d", i + 1);
            first = 0;
        }
}

int main(int argc, char **argv) {
    int i;
    if (argc != 2) {
        fprintf(stderr, "usage: %s GUID\n", argv[0]);
        return 2;
    }
    printf("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    printf("<fmiModelDescription fmiVersion=\"2.0\" modelName=\"%s\" guid=\"%s\" description=\"",
           MODEL.identifier, argv[1]);
    put_escaped(MODEL.description);
    printf("\" generationTool=\"hetcov fmu_build\" variableNamingConvention=\"flat\" numberOfEventIndicators=\"0\">\n");

    printf("  <ModelExchange modelIdentifier=\"%s\" canNotUseMemoryManagementFunctions=\"true\" "
           "canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\">\n", MODEL.identifier);
    put_sources();
    printf("  </ModelExchange>\n");
    printf("  <CoSimulation modelIdentifier=\"%s\" canHandleVariableCommunicationStepSize=\"true\" "
           "canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"true\" "
           "canSerializeFMUstate=\"true\">\n", MODEL.identifier);
    put_sources();
    printf("  </CoSimulation>\n");

    printf("  <LogCategories>\n"
           "    <Category name=\"logEvents\" description=\"life-cycle messages (debug logging)\"/>\n"
           "    <Category name=\"logStatusError\" description=\"errors\"/>\n"
           "  </LogCategories>\n");
    printf("  <DefaultExperiment startTime=\"0\" stopTime=\"10\" stepSize=\"0.05\"/>\n");

    printf("  <ModelVariables>\n");
    for (i = 0; i < MODEL.n_vars; i++) {
        const VarInfo *v = &MODEL.vars[i];
        printf("    <!-- %d --><ScalarVariable name=\"%s\" valueReference=\"%d\" causality=\"%s\" variability=\"%s\"",
               i + 1, v->name, i, v->causality, v->variability);
        if (v->calculated) printf(" initial=\"calculated\"");
        printf(" description=\"");
        put_escaped(v->description);
        printf("\">\n      <%s", v->type == T_REAL ? "Real" : "Integer");
        if (v->derivative_of >= 0) printf(" derivative=\"%d\"", v->derivative_of + 1);
        if (!v->calculated) {
            if (v->type == T_REAL)
                printf(" start=\"%.17g\"", v->start);
            else
                printf(" start=\"%d\"", (int)v->start);
        }
        if (v->min < v->max) {
            if (v->type == T_REAL)
                printf(" min=\"%.17g\" max=\"%.17g\"", v->min, v->max);
            else
                printf(" min=\"%d\" max=\"%d\"", (int)v->min, (int)v->max);
        }
        printf("/>\n    </ScalarVariable>\n");
    }
    printf("  </ModelVariables>\n");

    printf("  <ModelStructure>\n    <Outputs>\n");
    for (i = 0; i < MODEL.n_vars; i++)
        if (strcmp(MODEL.vars[i].causality, "output") == 0) {
            printf("      <Unknown index=\"%d\" dependencies=\"", i + 1);
            put_dependencies(MODEL.vars[i].deps);
            printf("\"/>\n");
        }
    printf("    </Outputs>\n");
    if (MODEL.n_states > 0) {
        printf("    <Derivatives>\n");
        for (i = 0; i < MODEL.n_states; i++) printf("      <Unknown index=\"%d\"/>\n", MODEL.deriv_vr[i] + 1);
        printf("    </Derivatives>\n");
    }
    printf("    <InitialUnknowns>\n");
    for (i = 0; i < MODEL.n_vars; i++) {
        const VarInfo *v = &MODEL.vars[i];
        int output = strcmp(v->causality, "output") == 0;
        if ((output && v->calculated) || (v->calculated && (is_state(i) || is_derivative(i))))
            printf("      <Unknown index=\"%d\"/>\n", i + 1);
    }
    printf("    </InitialUnknowns>\n  </ModelStructure>\n");
    printf("</fmiModelDescription>\n");
    return 0;
}
