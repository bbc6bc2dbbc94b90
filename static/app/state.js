// The playground's shared state, one object handed to every module that reads or replaces it:
// the scene being edited, the student's shader (kept apart from the scene, in the URL
// compressed), and the path edited last (where an error of a rule of two fields goes).

export function createState(scene) {
  return {
    scene,
    shader: { fragment: "", vertex: "", dialect: null, use: false },
    lastEdited: null,
  };
}
