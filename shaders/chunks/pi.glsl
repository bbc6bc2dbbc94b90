// The constants of the physically based models' normalisations.
const float PI = 3.14159265358979;
const float INV_PI = 0.318309886183791;
