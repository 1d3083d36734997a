//! Analysis of root shapes and ensemble statistics (filled in by the analysis issue).
