// Placeholder until the C API lands.
namespace clpt {}
