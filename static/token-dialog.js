// The dialog that asks for a token (index.html's #token-dialog): modal, so focus moves into
// it and Escape cancels; the server's words say why it asks; on close focus goes back to
// where it was.

const $ = (id) => document.getElementById(id);

// Resolves with the token typed (trimmed), or null if the user cancels.
export function askForToken(reason) {
  const dialog = $("token-dialog");
  const input = $("token-input");
  const back = document.activeElement;
  $("token-reason").textContent = reason;
  input.value = "";
  dialog.returnValue = "";
  dialog.showModal();
  input.focus();
  return new Promise((resolve) => {
    dialog.addEventListener("close", () => {
      const token = dialog.returnValue === "ok" ? input.value.trim() : "";
      input.value = ""; // the token stays in sessionStorage only, not in the page
      if (back && back.isConnected && typeof back.focus === "function") back.focus();
      resolve(token || null);
    }, { once: true });
  });
}
