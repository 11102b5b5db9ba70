"""Pictures: every matplotlib import of the library lives here (maze and game top views, the
paper's Figure 3, the experiments' figures), and so does the viser board scene that the offline
replay page and the web app share. Nothing below this layer draws."""
