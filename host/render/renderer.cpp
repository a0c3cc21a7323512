// Placeholder until the renderer lands.
namespace clpt {}
