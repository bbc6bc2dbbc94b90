// The tab's token, from the header: "Sign in" once the service has asked and the user said
// "not now" (it asks, then loads what the token opens), "Forget my token" while the tab
// holds one (the next request asks again: a shared computer, another student's turn).

import { forgetToken, signIn, storedToken, tokenEvents } from "../auth.js";
import { $, say } from "./dom.js";

// reload(): what to fetch again once signed in (the assets, the image).
export function session(reload) {
  const signInButton = $("sign-in");
  const signOutButton = $("sign-out");
  let asked = false; // the service wants a token (else the buttons never show)
  const update = () => {
    signOutButton.hidden = !storedToken();
    signInButton.hidden = !asked || !!storedToken();
  };
  tokenEvents.addEventListener("stored", update);
  tokenEvents.addEventListener("forgotten", update);
  tokenEvents.addEventListener("declined", () => { asked = true; update(); });
  signInButton.addEventListener("click", async () => {
    if (await signIn()) {
      signOutButton.focus(); // this button hides: focus goes to the one that takes its place
      say("Signed in for this tab.");
      reload();
    }
  });
  signOutButton.addEventListener("click", () => {
    forgetToken();
    asked = true;
    update();
    signInButton.focus(); // the button hides: focus goes to the one that takes its place
    say("Token forgotten: the next request asks for one.");
  });
  update();
}
